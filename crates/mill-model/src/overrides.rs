//! Changing single numbers of the configs without copying them: `--set
//! PATH=VALUE` on the command line, the swept parameters of a sweep, and the
//! ties between them all address a value by the same config path,
//! `<file>.<key>.<key>...`, with `<file>` one of [`HEADS`]:
//!
//! * `model`: the model file (configs/model/default.toml), e.g. `model.drive.f_ref_hz`;
//! * `geometry`: the skeleton, e.g. `geometry.suspension.translation`;
//! * `muscles`: the per-muscle sets the model reads, e.g. `muscles.gm1.v0`;
//! * `pattern`: the burst pattern, e.g. `pattern.neurons.LG.duty`;
//! * `network`: the network file, e.g. `network.cells.LG.g_h`.
//!
//! A value replaces one that exists (a path that is not in the file is an
//! error, so a typo cannot pass silently) and must have its type: a number
//! for a number (an integer where the file has an integer), `true`/`false`
//! for a boolean, text for text (quotes optional).

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::model::Source;

/// The files a path can address.
pub const HEADS: [&str; 6] = [
    "model",
    "geometry",
    "muscles",
    "pattern",
    "network",
    "experiment",
];

/// One `PATH=VALUE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Full config path, e.g. `muscles.gm1.v0`.
    pub path: String,
    /// The value, parsed as TOML (text that is not TOML is a string).
    pub value: toml::Value,
    /// The value as typed, when it was (`--set`): text for a text key even
    /// if it reads as a number (`--set pattern.name=3`).
    pub typed: Option<String>,
}

impl Override {
    /// Parses `PATH=VALUE`; `origin` names where it came from (e.g. `--set`).
    pub fn parse(origin: &str, arg: &str) -> Result<Self, ModelError> {
        let Some((path, value)) = arg.split_once('=') else {
            return Err(invalid(
                origin,
                arg,
                "",
                "must be PATH=VALUE, e.g. muscles.gm1.v0=5.06",
            ));
        };
        let path = path.trim();
        check_path(origin, path)?;
        let value = value.trim();
        // One value, never a fragment of a file: `5\n[gm1]\nf_max = 1e9`
        // must not set v0 and drop (or worse, apply) the rest.
        if value.chars().any(char::is_control) {
            return Err(invalid(
                origin,
                path,
                value.escape_debug(),
                "a value is one TOML value on one line (a number, true/false, a string, an \
                 array); it may not hold line breaks or other control characters",
            ));
        }
        let parsed = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
            Ok(mut t) if t.len() == 1 => t.remove("v"),
            _ => None,
        };
        // Text that is not a TOML value is a bare string (quotes optional);
        // a number key then refuses it by its type.
        let parsed = parsed.unwrap_or_else(|| toml::Value::String(value.to_owned()));
        Ok(Self {
            path: path.to_owned(),
            value: parsed,
            typed: Some(value.to_owned()),
        })
    }

    /// `path` set to a value given typed, not as text (a program's: the
    /// Python package's `set={"muscles.gm1.v0": 5.06}`); `origin` names
    /// where it came from. Numbers must be finite.
    pub fn value(origin: &str, path: &str, value: toml::Value) -> Result<Self, ModelError> {
        let path = path.trim();
        check_path(origin, path)?;
        fn finite(v: &toml::Value) -> bool {
            match v {
                toml::Value::Float(x) => x.is_finite(),
                toml::Value::Array(a) => a.iter().all(finite),
                _ => true,
            }
        }
        if !finite(&value) {
            return Err(invalid(origin, path, &value, "must be a finite number"));
        }
        let typed = match &value {
            toml::Value::String(s) => Some(s.clone()),
            _ => None,
        };
        Ok(Self {
            path: path.to_owned(),
            value,
            typed,
        })
    }

    /// A number at `path`.
    pub fn number(path: &str, value: f64) -> Self {
        Self {
            path: path.to_owned(),
            value: toml::Value::Float(value),
            typed: None,
        }
    }

    /// The file head (`muscles`) and the key path inside it (`gm1.v0`).
    pub fn split(&self) -> (&str, &str) {
        split(&self.path)
    }

    /// `PATH=VALUE` as given, for records and names.
    pub fn text(&self) -> String {
        match &self.value {
            toml::Value::String(s) => format!("{}={s}", self.path),
            v => format!("{}={v}", self.path),
        }
    }
}

/// The head and the rest of a config path.
pub fn split(path: &str) -> (&str, &str) {
    path.split_once('.').unwrap_or((path, ""))
}

/// Checks that `path` starts with one of [`HEADS`] and names a key.
pub fn check_path(origin: &str, path: &str) -> Result<(), ModelError> {
    let (head, rest) = split(path);
    if !HEADS.contains(&head) || rest.is_empty() || rest.split('.').any(str::is_empty) {
        return Err(invalid(
            origin,
            path,
            "",
            "a config path is <file>.<key>[.<key>...] with <file> one of model, geometry, \
             muscles, pattern, network, experiment (e.g. muscles.gm1.v0)",
        ));
    }
    Ok(())
}

/// Every override of a command, applied to the texts it reads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides(pub Vec<Override>);

impl Overrides {
    /// Parses every `--set` argument.
    pub fn parse(args: &[String]) -> Result<Self, ModelError> {
        let list = args
            .iter()
            .map(|a| Override::parse("--set", a))
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(list)
    }

    /// A set of overrides; each path at most once.
    pub fn new(list: Vec<Override>) -> Result<Self, ModelError> {
        for (i, a) in list.iter().enumerate() {
            if list[..i].iter().any(|b| b.path == a.path) {
                return Err(invalid(
                    "--set",
                    &a.path,
                    a.text(),
                    "is set twice; give each path once",
                ));
            }
        }
        Ok(Self(list))
    }

    /// No override.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Refuses overrides of files that `command` does not read.
    pub fn check_heads(&self, command: &str, heads: &[&str]) -> Result<(), ModelError> {
        match self.0.iter().find(|o| !heads.contains(&o.split().0)) {
            None => Ok(()),
            Some(o) => Err(invalid(
                "--set",
                &o.path,
                o.text(),
                &format!(
                    "{command} reads no `{}` file here; it can set {}",
                    o.split().0,
                    heads.join(", ")
                ),
            )),
        }
    }

    /// `src` (the `head` file) with this set's values for `head` applied; its
    /// name then says so, so that an error about a value names the override.
    pub fn apply(&self, head: &str, src: &Source) -> Result<Source, ModelError> {
        let mine: Vec<&Override> = self.0.iter().filter(|o| o.split().0 == head).collect();
        if mine.is_empty() {
            return Ok(src.clone());
        }
        let mut doc: toml::Table = parse_toml(&src.name, &src.text)?;
        for o in &mine {
            set_in(&src.name, &mut doc, o)?;
        }
        let text =
            toml::to_string(&doc).map_err(|e| invalid(&src.name, head, "", &e.to_string()))?;
        // Name at most three (a sweep may set a hundred), so messages stay readable.
        let mut list: Vec<String> = mine.iter().take(3).map(|o| o.text()).collect();
        if mine.len() > 3 {
            list.push(format!("... ({} values set)", mine.len()));
        }
        Ok(Source {
            name: format!("{} with --set {}", src.name, list.join(" --set ")),
            text,
        })
    }

    /// Every override as `PATH=VALUE`.
    pub fn texts(&self) -> Vec<String> {
        self.0.iter().map(Override::text).collect()
    }
}

/// Sets `o` in `doc` (the file `file`), type-checked against the value it replaces.
fn set_in(file: &str, doc: &mut toml::Table, o: &Override) -> Result<(), ModelError> {
    let (_, rest) = o.split();
    let fail = |rule: String| invalid(file, &o.path, o.text(), &rule);
    let mut here = toml::Value::Table(std::mem::take(doc));
    let result = (|| {
        let mut node = &mut here;
        for k in rest.split('.') {
            node = match node {
                toml::Value::Table(t) => {
                    let there = known(t);
                    t.get_mut(k)
                        .ok_or_else(|| fail(format!("no key `{k}` in this file{there}")))?
                }
                // A list of tables ([[synapse]]) by position from 0.
                toml::Value::Array(a) => {
                    let len = a.len();
                    k.parse::<usize>()
                        .ok()
                        .and_then(|i| a.get_mut(i))
                        .ok_or_else(|| {
                            fail(format!(
                                "`{k}` is not a position in this list of {len} (0 to {})",
                                len.saturating_sub(1)
                            ))
                        })?
                }
                _ => return Err(fail(format!("there is no `{k}` inside a value"))),
            };
        }
        let new = typed(node, o).ok_or_else(|| {
            fail(format!(
                "the file has {} here, and the value given is {}",
                kind(node),
                kind(&o.value)
            ))
        })?;
        *node = new;
        Ok(())
    })();
    if let toml::Value::Table(t) = here {
        *doc = t;
    }
    result
}

/// The keys there are, for an error message.
fn known(table: &toml::Table) -> String {
    if table.is_empty() {
        return String::new();
    }
    let keys: Vec<&str> = table.keys().map(String::as_str).collect();
    format!(" (there: {})", keys.join(", "))
}

/// `o`'s value as a value of `old`'s type, if it is one.
fn typed(old: &toml::Value, o: &Override) -> Option<toml::Value> {
    use toml::Value as V;
    match (old, &o.value) {
        (V::Float(_), V::Float(x)) => Some(V::Float(*x)),
        (V::Float(_), V::Integer(i)) => Some(V::Float(*i as f64)),
        (V::Integer(_), V::Integer(i)) => Some(V::Integer(*i)),
        (V::Integer(_), V::Float(x)) if x.fract() == 0.0 && x.abs() < 9.0e15 => {
            Some(V::Integer(*x as i64))
        }
        (V::Boolean(_), V::Boolean(b)) => Some(V::Boolean(*b)),
        (V::String(_), V::String(s)) => Some(V::String(s.clone())),
        (V::String(_), _) => o.typed.clone().map(V::String),
        (V::Array(_), V::Array(a)) => Some(V::Array(a.clone())),
        _ => None,
    }
}

/// The name of a value's type, for an error message.
fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::String(_) => "text",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
        toml::Value::Datetime(_) => "a date",
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn src() -> Source {
        Source {
            name: "m.toml".into(),
            text: "n = 2\nname = \"x\"\n[gm1]\nv0 = 10.0\nflag = true\n".into(),
        }
    }

    fn apply(args: &[&str]) -> Result<Source, ModelError> {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        Overrides::parse(&args)?.apply("muscles", &src())
    }

    #[test]
    fn sets_typed_values_and_says_so_in_the_name() {
        let s = apply(&["muscles.gm1.v0=5.06", "muscles.n=3", "muscles.name=y"]).unwrap();
        let t: toml::Table = toml::from_str(&s.text).unwrap();
        assert_eq!(t["gm1"]["v0"].as_float(), Some(5.06));
        assert_eq!(t["n"].as_integer(), Some(3));
        assert_eq!(t["name"].as_str(), Some("y"));
        assert_eq!(t["gm1"]["flag"].as_bool(), Some(true));
        assert!(s.name.contains("--set muscles.gm1.v0=5.06"), "{}", s.name);
        // an integer where the file has a number is that number
        let s = apply(&["muscles.gm1.v0=5"]).unwrap();
        let t: toml::Table = toml::from_str(&s.text).unwrap();
        assert_eq!(t["gm1"]["v0"].as_float(), Some(5.0));
    }

    #[test]
    fn errors_name_the_path_and_the_rule() {
        let e = |args: &[&str]| apply(args).unwrap_err().to_string();
        assert!(e(&["muscles.gm1.v1=5"]).contains("no key `v1`"));
        assert!(e(&["muscles.gm1.v1=5"]).contains("there: flag, v0"));
        assert!(e(&["muscles.gm9.v0=5"]).contains("no key `gm9`"));
        assert!(e(&["muscles.gm1.v0=fast"]).contains("has a number here"));
        assert!(e(&["muscles.gm1.flag=1"]).contains("true or false"));
        assert!(e(&["muscles.n=2.5"]).contains("an integer"));
        assert!(e(&["muscles.gm1.v0.x=5"]).contains("no `x` inside a value"));
        assert!(e(&["muscles.gm1.v0"]).contains("PATH=VALUE"));
        assert!(e(&["gm1.v0=1"]).contains("<file>.<key>"));
        assert!(e(&["muscles..v0=1"]).contains("<file>.<key>"));
        assert!(e(&["muscles.n=1", "muscles.n=2"]).contains("set twice"));
    }

    #[test]
    fn lists_of_tables_are_addressed_by_position() {
        let src = Source {
            name: "n.toml".into(),
            text: "[[synapse]]\ng = 1.0\n[[synapse]]\ng = 2.0\n".into(),
        };
        let set = |a: &str| {
            Overrides::parse(&[a.to_owned()])
                .unwrap()
                .apply("network", &src)
        };
        let t: toml::Table = toml::from_str(&set("network.synapse.1.g=5").unwrap().text).unwrap();
        assert_eq!(t["synapse"][1]["g"].as_float(), Some(5.0));
        assert_eq!(t["synapse"][0]["g"].as_float(), Some(1.0));
        let e = set("network.synapse.2.g=5").unwrap_err().to_string();
        assert!(e.contains("not a position in this list of 2"), "{e}");
    }

    #[test]
    fn heads_a_command_does_not_read_are_refused() {
        let o = Overrides::parse(&["network.cells.LG.g=1".into()]).unwrap();
        let e = o
            .check_heads("simulate --pattern", &["model", "muscles"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("reads no `network` file"), "{e}");
        assert!(o.check_heads("x", &["network"]).is_ok());
    }
}
