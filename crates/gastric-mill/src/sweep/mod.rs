//! Parameter sweeps: a grid or a seeded Latin hypercube over any number in
//! the model, geometry, muscle or pattern configs, addressed by its config
//! path; one row of chewing metrics per run. Runs are independent and
//! deterministic, so a sweep can be split into shards, interrupted and
//! resumed, and its rows do not depend on the order or the thread count.
//!
//! A parameter path is a config path of [`crate::overrides`]
//! (`<file>.<key>.<key>...`, the same as `--set`); e.g. `muscles.gm1.f_max`,
//! `geometry.suspension.translation`, `pattern.period`,
//! `pattern.neurons.LG.duty`, `model.activation.tau_a`, and in a sweep driven
//! by the network, `network.cells.LG.tau_s`. A tie sets a path to the value
//! of a swept one in every run (`tie = { "pattern.neurons.MG.duty" =
//! "pattern.neurons.LG.duty" }`).

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::model::{MillModel, Observation, SolverConfig, Source};
use crate::overrides::{Override, Overrides, check_path, split};
use crate::pattern::{BurstPattern, SplitMix64, drives};
use crate::simulate::{RunOptions, RunOutcome, run};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::ControlFlow;

mod paired;

use paired::paired_columns;
pub use paired::{MAX_CRITERIA, PAIR_METRICS, retry_ladder, solver_label};

/// How the runs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Design {
    /// Every combination of the parameters' `values` (or `steps` evenly spaced over `range`).
    Grid,
    /// A Latin hypercube of `samples` points over the parameters' `range`s,
    /// seeded; analysed by PRCC.
    Lhs,
    /// A Saltelli design of `samples` base rows (`samples (d + 2)` runs)
    /// over the `range`s, for Sobol indices (crate `gsa`).
    Sobol,
    /// `samples` Morris trajectories (`samples (d + 1)` runs) on a grid of
    /// `levels` levels over the `range`s, for screening.
    Morris,
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweptParam {
    /// Config path, e.g. `muscles.gm1.f_max`.
    pub path: String,
    /// Grid values (grid design).
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// Lower and upper bound (LHS; grid with `steps`).
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    /// Number of evenly spaced grid values over `range`.
    #[serde(default)]
    pub steps: Option<usize>,
    /// Lower and upper bound as factors of the base configs' value (LHS,
    /// Sobol, Morris; instead of `range`): `[0.5, 2.0]` is half to twice it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<[f64; 2]>,
    /// Lower and upper bound as offsets added to the base configs' value
    /// (instead of `range`): `[-0.5, 0.5]` is within 0.5 of it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<[f64; 2]>,
    /// How values are spread over the range: `log` (evenly in the
    /// logarithm: as many samples below the range's geometric middle as
    /// above it) or `linear`. Default: `log` for a `factor` range (a
    /// multiplicative uncertainty), `linear` for `range` and `shift`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Scale>,
    /// Where the range comes from (a citation, or "assumed" and why);
    /// required by `cargo xtask robustness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

/// How a swept parameter's values are spread over its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Evenly in the value.
    Linear,
    /// Evenly in the logarithm of the value (both bounds > 0): the median of
    /// a uniform draw is the geometric middle `sqrt(lo hi)`.
    Log,
}

impl SweptParam {
    /// The scale in effect ([`SweptParam::scale`] and its default).
    pub fn scale(&self) -> Scale {
        self.scale.unwrap_or(if self.factor.is_some() {
            Scale::Log
        } else {
            Scale::Linear
        })
    }

    /// The value at `u` in [0, 1] of the range `r`, on this parameter's scale.
    pub fn at(&self, r: [f64; 2], u: f64) -> f64 {
        match self.scale() {
            Scale::Linear => r[0] + (r[1] - r[0]) * u,
            Scale::Log => r[0] * (r[1] / r[0]).powf(u),
        }
    }
}

/// The claim a paired sweep tests in every run: the second pattern's
/// `metric` exceeds the first's by more than `min_relative` of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// A chewing metric (default: the seed's, forward movement while closed).
    #[serde(default = "seed_claim_metric")]
    pub metric: String,
    /// Smallest relative increase that counts as the claim holding (default 0).
    #[serde(default)]
    pub min_relative: f64,
    /// Other closed criteria (`closed_gap_change`, mm, increasing) at which
    /// every sample also measures the claim, from the same runs: the
    /// columns `effect@<c>` and `holds@<c>`. The criterion is the analysis's,
    /// not the animal's, so a robustness analysis reports the claim as a
    /// function of it instead of sampling it with the biology.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub criteria: Vec<f64>,
}

fn seed_claim_metric() -> String {
    "forward_while_closed".to_owned()
}

impl Default for Claim {
    fn default() -> Self {
        Self {
            metric: seed_claim_metric(),
            min_relative: 0.0,
            criteria: Vec::new(),
        }
    }
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Name (the results file is `<name>.csv`).
    pub name: String,
    /// Burst pattern: a preset name or a file (relative to the sweep file).
    /// Exactly one of `pattern` and `network`.
    #[serde(default)]
    pub pattern: Option<String>,
    /// Network driving the mill: `gastric` (the shipped one) or a file
    /// (relative to the sweep file); its numbers are addressed as `network.`.
    #[serde(default)]
    pub network: Option<String>,
    /// Two patterns (presets or files) run with the same parameters in every
    /// run of the sweep (instead of `pattern`): each row has both runs'
    /// metrics and the [`Claim`]'s effect, second minus first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<Vec<String>>,
    /// After each run's values are set, scale every muscle's lengths and
    /// `v0` so that it spans its path at rest in that run's geometry (the
    /// rule of `cargo xtask scale-muscles`, [`crate::scaling::scale`]); needed
    /// when attachment points or `rest_fraction` are swept. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub lengths_follow_paths: bool,
    /// With `compare`: the claim tested (default [`Claim::default`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claim: Option<Claim>,
    /// With `network`: a modulator preset of the network file.
    #[serde(default)]
    pub modulator: Option<String>,
    /// With `network`: sensory feedback on (the intact animal, default) or off.
    #[serde(default = "yes")]
    pub closed_loop: bool,
    /// Simulated time per run, s.
    pub duration: f64,
    /// Grid or LHS.
    pub design: Design,
    /// LHS: number of runs.
    #[serde(default)]
    pub samples: Option<usize>,
    /// LHS, Sobol, Morris: seed.
    #[serde(default)]
    pub seed: u64,
    /// Morris: grid levels (even; default 4).
    #[serde(default)]
    pub levels: Option<usize>,
    /// The swept parameters.
    #[serde(rename = "parameter")]
    pub parameters: Vec<SweptParam>,
    /// Tied paths: each key takes, in every run, the value of the swept
    /// parameter its value names.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tie: BTreeMap<String, String>,
    /// Solver settings for every run, replacing the model's `[solver]`
    /// (same keys); absent: the model's.
    #[serde(default)]
    pub solver: Option<SolverConfig>,
    /// With `compare`: a pair in which a run fails is run again at the
    /// tighter settings of [`retry_ladder`] before the failure counts
    /// (default true); the row's `solver` names the setting that settled it.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub retry: bool,
}

fn is_true(b: &bool) -> bool {
    *b
}

fn yes() -> bool {
    true
}

/// The design of a Sobol or Morris sweep on the unit cube.
#[derive(Debug, Clone)]
pub enum UnitDesign {
    /// Saltelli.
    Sobol(gsa::SaltelliDesign),
    /// Morris.
    Morris(gsa::MorrisDesign),
}

/// The base configuration texts a sweep edits.
#[derive(Debug, Clone)]
pub struct BaseConfigs {
    /// The model file.
    pub model: Source,
    /// Geometry.
    pub geometry: Source,
    /// Muscles.
    pub muscles: Source,
    /// The motor input: a burst pattern, or a network driving the mill.
    pub input: InputConfig,
}

/// What drives the runs of a sweep.
#[derive(Debug, Clone)]
pub enum InputConfig {
    /// A burst pattern (`pattern.` paths).
    Pattern(Source),
    /// A network (`network.` paths).
    Network(Source),
    /// Two burst patterns run with the same model (`compare`); their
    /// numbers are not swept.
    Paired(Source, Source),
}

impl InputConfig {
    /// The file head its paths use.
    pub fn head(&self) -> &'static str {
        match self {
            InputConfig::Pattern(_) | InputConfig::Paired(..) => "pattern",
            InputConfig::Network(_) => "network",
        }
    }

    /// The file (the first of a pair).
    pub fn source(&self) -> &Source {
        match self {
            InputConfig::Pattern(s) | InputConfig::Network(s) | InputConfig::Paired(s, _) => s,
        }
    }

    /// Every file's text, for fingerprints.
    pub fn texts(&self) -> Vec<&str> {
        match self {
            InputConfig::Pattern(s) | InputConfig::Network(s) => vec![&s.text],
            InputConfig::Paired(a, b) => vec![&a.text, &b.text],
        }
    }
}

impl BaseConfigs {
    /// The shipped model, geometry and muscle files with `pattern`.
    pub fn shipped(pattern: Source) -> Result<Self, ModelError> {
        Self::shipped_with(InputConfig::Pattern(pattern))
    }

    /// The shipped model, geometry and muscle files with `input`.
    pub fn shipped_with(input: InputConfig) -> Result<Self, ModelError> {
        use crate::geometry::shipped_file;
        Ok(Self {
            model: shipped_file("default.toml")?,
            geometry: shipped_file("geometry.toml")?,
            muscles: shipped_file("muscles.toml")?,
            input,
        })
    }

    /// The file a config path's head addresses.
    fn file(&self, head: &str) -> Option<&Source> {
        match head {
            "model" => Some(&self.model),
            "geometry" => Some(&self.geometry),
            "muscles" => Some(&self.muscles),
            h if h == self.input.head() && !matches!(self.input, InputConfig::Paired(..)) => {
                Some(self.input.source())
            }
            _ => None,
        }
    }
}

/// The metrics columns of a row, after the run index and the parameters.
pub const METRICS: [&str; 13] = [
    "complete",
    "cycles",
    "forward_excursion",
    "gap_open",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
    "cut_and_grind",
    "squeeze",
    "other",
    "steps",
    "rhs_evals",
    "error",
];

impl SweepSpec {
    /// Checks the spec; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), ModelError> {
        crate::config::check_name(file, "name", &self.name)?;
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(invalid(
                file,
                "duration",
                self.duration,
                "must be finite and > 0 (s)",
            ));
        }
        if self.parameters.is_empty() {
            return Err(invalid(
                file,
                "parameter",
                "[]",
                "needs at least one [[parameter]]",
            ));
        }
        let input_head = match (&self.pattern, &self.network, &self.compare) {
            (Some(_), None, None) => "pattern",
            (None, Some(_), None) => "network",
            (None, None, Some(_)) => "compare",
            _ => {
                return Err(invalid(
                    file,
                    "pattern",
                    "",
                    "a sweep needs exactly one of `pattern` (a preset or file), `network`, and \
                     `compare` (two patterns)",
                ));
            }
        };
        if let Some(pair) = &self.compare {
            let labels = self.labels();
            if pair.len() != 2 || labels[0] == labels[1] {
                return Err(invalid(
                    file,
                    "compare",
                    format!("{pair:?}"),
                    "needs two patterns with different names, e.g. [\"spontaneous\", \"proctolin\"]",
                ));
            }
            for l in &labels {
                crate::config::check_name(file, "compare", l)?;
            }
        }
        if let Some(claim) = &self.claim {
            if self.compare.is_none() {
                return Err(invalid(
                    file,
                    "claim",
                    "",
                    "belongs to a sweep that compares two patterns (`compare`)",
                ));
            }
            if !CLAIM_METRICS.contains(&claim.metric.as_str()) {
                return Err(invalid(
                    file,
                    "claim.metric",
                    &claim.metric,
                    &format!("must be one of {}", CLAIM_METRICS.join(", ")),
                ));
            }
            if !claim.min_relative.is_finite() {
                return Err(invalid(
                    file,
                    "claim.min_relative",
                    claim.min_relative,
                    "must be finite",
                ));
            }
            let c = &claim.criteria;
            if c.len() > MAX_CRITERIA
                || c.iter().any(|x| !(x.is_finite() && *x > 0.0))
                || c.windows(2).any(|w| w[0] >= w[1])
            {
                return Err(invalid(
                    file,
                    "claim.criteria",
                    format!("{c:?}"),
                    &format!(
                        "must be at most {MAX_CRITERIA} finite values of `closed_gap_change` > 0 mm, \
                         increasing"
                    ),
                ));
            }
            if !c.is_empty() && claim.metric != "forward_while_closed" {
                return Err(invalid(
                    file,
                    "claim.criteria",
                    format!("{c:?}"),
                    "the closed criterion varies `forward_while_closed` only",
                ));
            }
        }
        if input_head != "pattern" && self.modulator.is_some() {
            return Err(invalid(
                file,
                "modulator",
                self.modulator.as_deref().unwrap_or(""),
                "a modulator preset belongs to a `network` sweep (a pattern preset already is one)",
            ));
        }
        let check = |key: &str, path: &str| -> Result<(), ModelError> {
            check_path(file, path).map_err(|_| {
                invalid(
                    file,
                    key,
                    path,
                    "must be a config path <file>.<key>... with <file> one of model, geometry,                      muscles, and pattern or network (whichever drives this sweep)",
                )
            })?;
            let head = split(path).0;
            if !matches!(
                head,
                "model" | "geometry" | "muscles" | "pattern" | "network"
            ) {
                return Err(invalid(
                    file,
                    key,
                    path,
                    "a sweep sets the model, geometry, muscles and its pattern or network",
                ));
            }
            if input_head == "compare" && matches!(head, "pattern" | "network") {
                return Err(invalid(
                    file,
                    key,
                    path,
                    "a sweep that compares two patterns sets the model, geometry and muscles; \
                     the patterns' numbers are what is compared, not swept",
                ));
            }
            if matches!(head, "pattern" | "network") && head != input_head {
                return Err(invalid(
                    file,
                    key,
                    path,
                    &format!("this sweep is driven by a {input_head}, not a {head}"),
                ));
            }
            Ok(())
        };
        for (i, p) in self.parameters.iter().enumerate() {
            let key = |k: &str| format!("parameter[{i}].{k}");
            check(&key("path"), &p.path)?;
            if self.parameters[..i].iter().any(|q| q.path == p.path) {
                return Err(invalid(file, &key("path"), &p.path, "is swept twice"));
            }
            for (name, r) in [("range", p.range), ("factor", p.factor), ("shift", p.shift)] {
                if let Some(r) = r {
                    if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                        return Err(invalid(
                            file,
                            &key(name),
                            format!("{r:?}"),
                            "needs finite lower < upper",
                        ));
                    }
                }
            }
            if p.scale.is_some() && p.values.is_some() {
                return Err(invalid(
                    file,
                    &key("scale"),
                    "",
                    "belongs to a `range` or `factor`; a grid of `values` runs them as given",
                ));
            }
            if p.scale() == Scale::Log {
                for (name, r) in [("range", p.range), ("factor", p.factor), ("shift", p.shift)] {
                    if let Some(r) = r.filter(|r| name != "shift" && r[0] <= 0.0) {
                        return Err(invalid(
                            file,
                            &key(name),
                            format!("{r:?}"),
                            "a log-scaled range needs both bounds > 0 (or `scale = \"linear\"`)",
                        ));
                    }
                }
            }
            let given = [
                p.range.is_some(),
                p.values.is_some(),
                p.factor.is_some(),
                p.shift.is_some(),
            ];
            if given.iter().filter(|g| **g).count() > 1 {
                return Err(invalid(
                    file,
                    &key("range"),
                    "",
                    "give one of `range`, `values`, `factor` (times the base value) and \
                     `shift` (added to the base value)",
                ));
            }
            match self.design {
                Design::Grid => {
                    if p.factor.is_some() || p.shift.is_some() {
                        return Err(invalid(
                            file,
                            &key("factor"),
                            "",
                            "a grid takes `values`, or `range` and `steps`",
                        ));
                    }
                    let ok = p
                        .values
                        .as_ref()
                        .is_some_and(|v| !v.is_empty() && v.iter().all(|x| x.is_finite()))
                        || (p.range.is_some() && p.steps.is_some_and(|s| s >= 2));
                    if !ok {
                        return Err(invalid(
                            file,
                            &key("values"),
                            "",
                            "a grid parameter needs finite `values`, or `range` and `steps` >= 2",
                        ));
                    }
                }
                Design::Lhs | Design::Sobol | Design::Morris => {
                    if p.range.is_none() && p.factor.is_none() && p.shift.is_none() {
                        return Err(invalid(
                            file,
                            &key("range"),
                            "",
                            "a parameter of an LHS, Sobol or Morris design needs a `range` \
                             (or `factor` or `shift`, relative to its base value)",
                        ));
                    }
                }
            }
        }
        for (target, source) in &self.tie {
            let key = format!("tie.\"{target}\"");
            check(&key, target)?;
            if self.parameters.iter().any(|p| &p.path == target) {
                return Err(invalid(
                    file,
                    &key,
                    source,
                    "is swept itself; a tied path follows a swept one",
                ));
            }
            if !self.parameters.iter().any(|p| &p.path == source) {
                return Err(invalid(
                    file,
                    &key,
                    source,
                    "must name one of the swept parameters' paths",
                ));
            }
        }
        if let Some(solver) = &self.solver {
            solver.validate(file, "solver")?;
        }
        let need = match self.design {
            Design::Grid => 0,
            Design::Lhs => 1,
            Design::Sobol | Design::Morris => 2,
        };
        if need > 0 && self.samples.is_none_or(|s| s < need) {
            return Err(invalid(
                file,
                "samples",
                self.samples.map_or(String::new(), |s| s.to_string()),
                match self.design {
                    Design::Lhs => "an LHS design needs `samples` > 0",
                    Design::Sobol => {
                        "a Sobol design needs `samples` >= 2 base rows (a power of two, e.g. 1024)"
                    }
                    _ => "a Morris design needs `samples` >= 2 trajectories (e.g. 20)",
                },
            ));
        }
        if self.design == Design::Sobol && self.parameters.len() > gsa::MAX_DIM {
            return Err(invalid(
                file,
                "parameter",
                self.parameters.len(),
                "a Sobol design takes at most 128 parameters",
            ));
        }
        if let Some(l) = self.levels {
            if self.design != Design::Morris || l < 2 || l % 2 != 0 {
                return Err(invalid(
                    file,
                    "levels",
                    l,
                    "belongs to a Morris design and must be even and >= 2 (e.g. 4)",
                ));
            }
        }
        Ok(())
    }

    /// The parameter values of every run, in run order (deterministic).
    pub fn runs(&self) -> Vec<Vec<f64>> {
        match self.design {
            Design::Grid => {
                let axes: Vec<Vec<f64>> = self
                    .parameters
                    .iter()
                    .map(|p| match (&p.values, p.range, p.steps) {
                        (Some(v), _, _) => v.clone(),
                        (None, Some(r), Some(n)) => (0..n)
                            .map(|k| round12(p.at(r, k as f64 / (n - 1) as f64)))
                            .collect(),
                        _ => vec![],
                    })
                    .collect();
                let total: usize = axes.iter().map(Vec::len).product();
                (0..total)
                    .map(|mut idx| {
                        // The last parameter varies fastest.
                        let mut row = vec![0.0; axes.len()];
                        for (k, axis) in axes.iter().enumerate().rev() {
                            row[k] = axis[idx % axis.len()];
                            idx /= axis.len();
                        }
                        row
                    })
                    .collect()
            }
            Design::Lhs => {
                let n = self.samples.unwrap_or(0);
                let mut rng = SplitMix64(self.seed);
                let mut cols: Vec<Vec<f64>> = Vec::new();
                for p in &self.parameters {
                    let r = p.range.unwrap_or([0.0, 1.0]);
                    // One point in each of n strata, then shuffled (Fisher-Yates).
                    let mut col: Vec<f64> = (0..n)
                        .map(|k| p.at(r, (k as f64 + rng.uniform()) / n as f64))
                        .collect();
                    for i in (1..n).rev() {
                        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                        col.swap(i, j);
                    }
                    cols.push(col);
                }
                (0..n)
                    .map(|i| cols.iter().map(|c| c[i]).collect())
                    .collect()
            }
            Design::Sobol | Design::Morris => {
                let points: Vec<Vec<f64>> = match self.unit_design() {
                    Some(UnitDesign::Sobol(d)) => (0..d.len()).map(|k| d.point(k)).collect(),
                    Some(UnitDesign::Morris(d)) => (0..d.len()).map(|k| d.point(k)).collect(),
                    None => Vec::new(),
                };
                points
                    .into_iter()
                    .map(|u| {
                        u.iter()
                            .zip(&self.parameters)
                            .map(|(x, p)| p.at(p.range.unwrap_or([0.0, 1.0]), *x))
                            .collect()
                    })
                    .collect()
            }
        }
    }

    /// The design on the unit cube of a Sobol or Morris sweep (`None` for the
    /// others, or settings `validate` refuses).
    pub fn unit_design(&self) -> Option<UnitDesign> {
        let d = self.parameters.len();
        let n = self.samples.unwrap_or(0);
        // The Sobol sequence takes a 32-bit seed: fold the 64 bits.
        let seed32 = (self.seed ^ (self.seed >> 32)) as u32;
        match self.design {
            Design::Sobol => gsa::SaltelliDesign::new(n, d, seed32)
                .ok()
                .map(UnitDesign::Sobol),
            Design::Morris => gsa::MorrisDesign::new(n, d, self.levels.unwrap_or(4), self.seed)
                .ok()
                .map(UnitDesign::Morris),
            _ => None,
        }
    }

    /// The overrides of one run: its parameter values and the ties.
    pub fn overrides(&self, values: &[f64]) -> Overrides {
        let mut list: Vec<Override> = self
            .parameters
            .iter()
            .zip(values)
            .map(|(p, v)| Override::number(&p.path, *v))
            .collect();
        for (target, source) in &self.tie {
            if let Some(k) = self.parameters.iter().position(|p| &p.path == source) {
                list.push(Override::number(target, values[k]));
            }
        }
        Overrides(list)
    }

    /// CSV header of the results.
    pub fn header(&self) -> String {
        let mut cols = vec!["run".to_owned()];
        cols.extend(self.parameters.iter().map(|p| p.path.clone()));
        cols.extend(self.metric_names());
        cols.join(",")
    }

    /// The names of the compared patterns (`compare`): a preset's name, a
    /// file's stem; empty for other sweeps.
    pub fn labels(&self) -> Vec<String> {
        self.compare
            .iter()
            .flatten()
            .map(|p| {
                std::path::Path::new(p)
                    .file_stem()
                    .map_or_else(|| p.clone(), |s| s.to_string_lossy().into_owned())
            })
            .collect()
    }

    /// The metric columns of a row, after the run index and the parameters:
    /// [`METRICS`]; with `compare`, [`METRICS`] once per pattern
    /// (`proctolin.cycles`) and then [`PAIR_METRICS`].
    pub fn metric_names(&self) -> Vec<String> {
        let labels = self.labels();
        if labels.is_empty() {
            return METRICS.iter().map(|m| m.to_string()).collect();
        }
        let mut out: Vec<String> = labels
            .iter()
            .flat_map(|l| METRICS.iter().map(move |m| format!("{l}.{m}")))
            .collect();
        out.extend(PAIR_METRICS.iter().map(|m| m.to_string()));
        for c in &self.claim().criteria {
            out.push(format!("effect@{c:?}"));
            out.push(format!("holds@{c:?}"));
        }
        out
    }

    /// The claim of a paired sweep.
    pub fn claim(&self) -> Claim {
        self.claim.clone().unwrap_or_default()
    }

    /// This spec with every `factor` or `shift` range made a `range` about
    /// its value in `base` (so that the rows and the fingerprint carry the
    /// numbers run); `file` (the sweep) names a range it gives wrongly.
    pub fn resolved(&self, file: &str, base: &BaseConfigs) -> Result<SweepSpec, ModelError> {
        let mut out = self.clone();
        let values = base_values(self, base)?;
        for (p, &v) in out.parameters.iter_mut().zip(&values) {
            // The plan records a log scale, which a resolved range no longer implies.
            if p.scale() == Scale::Log {
                p.scale = Some(Scale::Log);
            }
            let (factor, shift) = (p.factor.take(), p.shift.take());
            if factor.is_none() && shift.is_none() {
                continue;
            }
            let [a, b] = match (factor, shift) {
                (Some(f), _) => f.map(|f| round12(v * f)),
                (_, Some(s)) => s.map(|s| round12(v + s)),
                _ => [v, v],
            };
            if !(a.is_finite() && b.is_finite() && a != b) {
                let file = base
                    .file(split(&p.path).0)
                    .map_or("sweep", |f| f.name.as_str());
                return Err(invalid(
                    file,
                    &p.path,
                    v,
                    "a `factor` or `shift` range needs a finite base value (a `factor` one that is not 0)",
                ));
            }
            p.range = Some([a.min(b), a.max(b)]);
            if p.scale() == Scale::Log && a.min(b) <= 0.0 {
                return Err(invalid(
                    file,
                    &p.path,
                    format!("[{}, {}]", a.min(b), a.max(b)),
                    "a log-scaled range needs both bounds > 0 (a `factor` of a negative base \
                     value: give `scale = \"linear\"`)",
                ));
            }
        }
        Ok(out)
    }
}

/// The chewing metrics a [`Claim`] can compare.
pub const CLAIM_METRICS: [&str; 5] = [
    "forward_excursion",
    "gap_open",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
];

/// Most bootstrap resamples of a PRCC interval (each re-ranks the samples
/// and multiplies an `n x (d + 1)` matrix: 200 take seconds at 10 000
/// samples of 135 numbers).
pub const PRCC_RESAMPLES: usize = 200;

/// `x` to 12 significant digits: grid values computed from a range print
/// as the numbers meant (0.45, not 0.45000000000000007).
fn round12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// Where a run's observations go besides the analysis (a per-run trajectory).
pub type Sink<'a> = Option<&'a mut dyn FnMut(&Observation) -> ControlFlow<()>>;

/// Runs one point of a sweep and formats its CSV row (no newline).
pub fn run_point(spec: &SweepSpec, base: &BaseConfigs, index: usize, values: &[f64]) -> String {
    run_point_with(spec, base, index, values, None)
}

/// [`run_point`], with every observation of the run also given to `sink`
/// (a per-run trajectory; `Break` stops the run, e.g. on a write error).
pub fn run_point_with(
    spec: &SweepSpec,
    base: &BaseConfigs,
    index: usize,
    values: &[f64],
    sink: Sink<'_>,
) -> String {
    let mut row = format!("{index}");
    for v in values {
        row.push_str(&format!(",{v:?}"));
    }
    let cols = match &base.input {
        InputConfig::Paired(first, second) => paired_columns(spec, base, values, [first, second]),
        _ => outcome_columns(&simulate_point(spec, base, values, sink)),
    };
    for c in cols {
        row.push(',');
        row.push_str(&c.replace([',', '\n', '\r'], ";"));
    }
    row
}

/// The [`METRICS`] columns of a run, or of a run that could not be set up:
/// complete = false, the metrics empty, the reason in the last column.
fn outcome_columns(out: &Result<RunOutcome, ModelError>) -> Vec<String> {
    match out {
        Ok(out) => metric_columns(out),
        Err(e) => {
            let mut cols = vec![String::new(); METRICS.len()];
            cols[0] = "false".into();
            cols[METRICS.len() - 1] = e.to_string();
            cols
        }
    }
}

/// The model of one point of a sweep (`set`: its values and ties).
fn point_model(
    spec: &SweepSpec,
    base: &BaseConfigs,
    set: &Overrides,
) -> Result<MillModel, ModelError> {
    let geometry = set.apply("geometry", &base.geometry)?;
    let mut muscles = set.apply("muscles", &base.muscles)?;
    if spec.lengths_follow_paths {
        muscles = span_paths(&geometry, &muscles)?;
    }
    load_model(spec, &set.apply("model", &base.model)?, &geometry, &muscles)
}

/// `muscles` with every muscle scaled to span its path at rest in
/// `geometry` ([`SweepSpec::lengths_follow_paths`]).
fn span_paths(geometry: &Source, muscles: &Source) -> Result<Source, ModelError> {
    let skeleton = crate::geometry::load_geometry(&geometry.name, &geometry.text)?;
    let rest = skeleton.lengths(skeleton.rest());
    let mut set: BTreeMap<String, muscle_hill::HillParams> =
        parse_toml(&muscles.name, &muscles.text)?;
    for (i, name) in crate::model::MUSCLES.iter().enumerate() {
        if let Some(p) = set.get_mut(*name) {
            *p = crate::scaling::scale(p, rest[i], 1.0);
        }
    }
    let text = toml::to_string(&set).map_err(|e| invalid(&muscles.name, "", "", &e.to_string()))?;
    Ok(Source {
        name: format!("{} (lengths fitted to the paths at rest)", muscles.name),
        text,
    })
}

fn run_options(spec: &SweepSpec) -> RunOptions {
    RunOptions {
        duration: spec.duration,
        lag_every: None,
        trace: false,
    }
}

/// One run of `model` under the burst pattern `input`.
fn run_pattern(
    spec: &SweepSpec,
    model: &MillModel,
    input: &Source,
    sink: Sink<'_>,
) -> Result<RunOutcome, ModelError> {
    let mut ignore = |_: &Observation| ControlFlow::Continue(());
    let sink = sink.unwrap_or(&mut ignore);
    let pattern: BurstPattern = parse_toml(&input.name, &input.text)?;
    pattern.validate(&input.name)?;
    let d = drives(
        &pattern.generate(spec.duration),
        model.drive_params(),
        &input.name,
    )?;
    run(
        model,
        &d,
        pattern.cycle_starts(spec.duration),
        &run_options(spec),
        sink,
        |_| {},
    )
}

/// One run of a sweep at `values` (with its ties).
fn simulate_point(
    spec: &SweepSpec,
    base: &BaseConfigs,
    values: &[f64],
    sink: Sink<'_>,
) -> Result<RunOutcome, ModelError> {
    let set = spec.overrides(values);
    let model = point_model(spec, base, &set)?;
    let input = set.apply(base.input.head(), base.input.source())?;
    match &base.input {
        InputConfig::Pattern(_) | InputConfig::Paired(..) => {
            run_pattern(spec, &model, &input, sink)
        }
        InputConfig::Network(_) => {
            let mut ignore = |_: &Observation| ControlFlow::Continue(());
            let sink = sink.unwrap_or(&mut ignore);
            let opts = run_options(spec);
            let net = crate::closed_loop::load_network(&input, spec.modulator.as_deref())?;
            crate::closed_loop::run_loop_multirate(
                &model,
                &net,
                spec.closed_loop,
                &opts,
                sink,
                |_| {},
            )
            .map(|(out, _)| out)
        }
    }
}

/// The [`METRICS`] columns of an outcome: the chewing metrics empty when the
/// run has no steady cycle (absent, not zero), the reason in `error` when it
/// stopped early, the steps actually taken in either case.
fn metric_columns(out: &RunOutcome) -> Vec<String> {
    let s = &out.summary;
    // A run that stopped early has no metrics (docs/guarantees.md): its
    // cycles before the stop are not a steady rhythm.
    let have = s.cycles > 0 && out.divergence.is_none();
    let num = |v: f64| {
        if have {
            format!("{v:?}")
        } else {
            String::new()
        }
    };
    let count = |v: usize| if have { v.to_string() } else { String::new() };
    vec![
        (out.divergence.is_none()).to_string(),
        s.cycles.to_string(),
        num(s.forward_excursion),
        num(s.gap_open),
        num(s.gap_closed),
        num(s.closure_phase),
        num(s.forward_while_closed),
        count(s.cut_and_grind),
        count(s.squeeze),
        count(s.other),
        out.stats.steps.to_string(),
        out.stats.rhs_evals.to_string(),
        out.divergence.as_ref().map_or(String::new(), |d| {
            format!("stopped at t = {} s: {}", d.t, d.what)
        }),
    ]
}

/// Checks the cost of one run of `spec` (at the base values, no trajectory
/// written) against `limits`; returns its estimate (the bytes are those of
/// its trajectory, were it kept).
pub fn check_run_cost(
    spec: &SweepSpec,
    base: &BaseConfigs,
    limits: &crate::limits::Limits,
) -> Result<crate::limits::RunEstimate, ModelError> {
    let model = load_model(spec, &base.model, &base.geometry, &base.muscles)?;
    limits.check_run(&model, spec.duration, false)
}

/// The model of a sweep run from its (edited) texts, with the sweep's solver.
fn load_model(
    spec: &SweepSpec,
    model: &Source,
    geometry: &Source,
    muscles: &Source,
) -> Result<MillModel, ModelError> {
    let mut model = MillModel::load(model, |key, _| match key {
        "geometry" => Ok(geometry.clone()),
        _ => Ok(muscles.clone()),
    })?;
    if let Some(solver) = spec.solver {
        model = model.with_solver(solver);
    }
    Ok(model)
}

/// The number at a dotted `path` in a TOML text (lists of tables by
/// position, as [`crate::overrides`] addresses them).
pub fn get_value(file: &str, text: &str, path: &str) -> Result<f64, ModelError> {
    let doc: toml::Value = toml::Value::Table(parse_toml(file, text)?);
    let mut node = &doc;
    for k in path.split('.') {
        node = match node {
            toml::Value::Table(t) => t.get(k),
            toml::Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get(i)),
            _ => None,
        }
        .ok_or_else(|| invalid(file, path, "", &format!("no key `{k}`")))?;
    }
    match node {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        _ => Err(invalid(file, path, "", "is not a number")),
    }
}

/// The base configs' value of each swept parameter.
pub fn base_values(spec: &SweepSpec, base: &BaseConfigs) -> Result<Vec<f64>, ModelError> {
    spec.parameters
        .iter()
        .map(|p| {
            let (head, rest) = split(&p.path);
            let src = base.file(head).ok_or_else(|| {
                invalid("sweep", &p.path, "", "no such config file in this sweep")
            })?;
            get_value(&src.name, &src.text, rest)
        })
        .collect()
}

/// The metrics whose sensitivities are reported.
pub const SENSITIVITY_METRICS: [&str; 4] = [
    "forward_excursion",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
];

/// One parameter's sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// Config path.
    pub path: String,
    /// Base value.
    pub base: f64,
    /// `(dm/m)/(dp/p)` for each of [`SENSITIVITY_METRICS`].
    pub values: Vec<f64>,
}

/// Local sensitivities at the base point: for each parameter `p`, central
/// differences at `p (1 +- rel_step)`, normalised as `(dm / m) / (dp / p)`
/// (an elasticity: 1 means a 1 % change of the parameter changes the metric
/// by 1 %). Rows in parameter order: (path, base value, one value per
/// [`SENSITIVITY_METRICS`]). Points are run in parallel.
pub fn sensitivity(
    spec: &SweepSpec,
    base: &BaseConfigs,
    rel_step: f64,
) -> Result<Vec<Sensitivity>, ModelError> {
    use rayon::prelude::*;
    if !(rel_step.is_finite() && rel_step > 0.0 && rel_step <= 0.5) {
        return Err(invalid(
            "--step",
            "step",
            rel_step,
            "the relative step of the central differences must lie in (0, 0.5] (e.g. 0.01)",
        ));
    }
    let b = base_values(spec, base)?;
    // The metrics of one run; `moved`: which parameter was moved, for the message.
    let metric = |values: &[f64], moved: Option<usize>| -> Result<Vec<f64>, ModelError> {
        let at = || match moved {
            Some(i) => format!(
                "the run with {} = {:?} (base {:?} {} {rel_step:?} of it)",
                spec.parameters[i].path,
                values[i],
                b[i],
                if values[i] > b[i] { "plus" } else { "minus" }
            ),
            None => "the run at the base values".to_owned(),
        };
        let fail = |why: String| ModelError::Invalid {
            file: "sensitivity".into(),
            key: moved.map_or("base".into(), |i| spec.parameters[i].path.clone()),
            value: moved.map_or(String::new(), |i| format!("{:?}", values[i])),
            rule: format!("{} {why}", at()),
        };
        let cols = simulate_point(spec, base, values, None)
            .map(|out| metric_columns(&out))
            .map_err(|e| {
                fail(format!(
                    "cannot be set up ({e}); a smaller --step may keep it valid"
                ))
            })?;
        // cols follow METRICS: forward_excursion 2, gap_closed 4, closure_phase 5, forward_while_closed 6
        if !cols[METRICS.len() - 1].is_empty() {
            return Err(fail(format!(
                "{}; no difference can be taken",
                cols[METRICS.len() - 1]
            )));
        }
        if cols[2].is_empty() {
            return Err(fail(
                "has no steady cycle; no difference can be taken".into(),
            ));
        }
        Ok([2usize, 4, 5, 6]
            .iter()
            .map(|&k| cols[k].parse::<f64>().unwrap_or(f64::NAN))
            .collect())
    };
    let m0 = metric(&b, None)?;
    let rows: Vec<Result<Sensitivity, ModelError>> = spec
        .parameters
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let mut up = b.clone();
            let mut down = b.clone();
            up[i] = b[i] * (1.0 + rel_step);
            down[i] = b[i] * (1.0 - rel_step);
            let (mu, md) = (metric(&up, Some(i))?, metric(&down, Some(i))?);
            let s = (0..m0.len())
                .map(|k| {
                    let dm = (mu[k] - md[k]) / (2.0 * rel_step);
                    if m0[k].abs() > 1e-12 { dm / m0[k] } else { dm }
                })
                .collect();
            Ok(Sensitivity {
                path: p.path.clone(),
                base: b[i],
                values: s,
            })
        })
        .collect();
    rows.into_iter().collect()
}

/// The last column of a results file: the fingerprint of the sweep plan
/// that wrote the row.
pub const PLAN_COLUMN: &str = "plan";

/// A sweep ready to run: the spec, the base configs, every run's parameter
/// values, and the plan's fingerprint, which every results row carries so
/// that resume and merge can prove a row belongs to this plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The sweep file, parsed and validated.
    pub spec: SweepSpec,
    /// The configs it edits.
    pub base: BaseConfigs,
    /// Parameter values of every run, in run order.
    pub runs: Vec<Vec<f64>>,
    /// FNV-1a (64 bit, hex) of the program version, the parsed spec and the
    /// base config texts: any change to what a row means changes it.
    pub fingerprint: String,
}

/// A sweep file and the configs it edits: the shipped model, geometry and
/// muscles, and its input (a preset, or a pattern or network file beside
/// it; `network = "gastric"` is the shipped network), with `set` applied to
/// the model files and the input.
pub fn load_sweep(
    sweep: &std::path::Path,
    set: &[String],
) -> Result<(SweepSpec, BaseConfigs), ModelError> {
    use crate::geometry::{read_source, shipped_network_file, shipped_pattern};
    let name = sweep.display().to_string();
    let spec: SweepSpec = parse_toml(&name, &read_source(sweep)?.text)?;
    spec.validate(&name)?;
    let beside = |file: &str| {
        read_source(
            &sweep
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join(file),
        )
    };
    let pattern = |p: &str| match shipped_pattern(p) {
        Some(s) => Ok(s),
        None => beside(p),
    };
    let input = match (&spec.pattern, &spec.network, &spec.compare) {
        (Some(p), _, _) => InputConfig::Pattern(pattern(p)?),
        (None, Some(n), _) if n == "gastric" => InputConfig::Network(shipped_network_file()),
        (None, Some(n), _) => InputConfig::Network(beside(n)?),
        (None, None, Some(pair)) => InputConfig::Paired(pattern(&pair[0])?, pattern(&pair[1])?),
        (None, None, None) => {
            return Err(ModelError::Parse {
                file: name,
                message: "a sweep needs `pattern`, `network` or `compare`".into(),
            });
        }
    };
    let mut base = BaseConfigs::shipped_with(input)?;
    let set = Overrides::parse(set)?;
    // A --set on a swept or tied path would be overwritten in every run.
    let covers = |a: &str, b: &str| {
        a == b || b.starts_with(&format!("{a}.")) || a.starts_with(&format!("{b}."))
    };
    for o in &set.0 {
        let swept = spec.parameters.iter().map(|p| (p.path.as_str(), "swept"));
        let tied = spec.tie.keys().map(|k| (k.as_str(), "tied"));
        if let Some((p, how)) = swept.chain(tied).find(|(p, _)| covers(&o.path, p)) {
            return Err(crate::config::invalid(
                "--set",
                &o.path,
                o.typed.clone().unwrap_or_default(),
                &format!(
                    "{name} sweeps this value ({p} is {how}), so --set would be ignored in every \
                     run; change the sweep file's range instead"
                ),
            ));
        }
    }
    let mut heads = vec!["model", "geometry", "muscles"];
    if !matches!(base.input, InputConfig::Paired(..)) {
        heads.push(base.input.head());
    }
    set.check_heads("this sweep", &heads)?;
    base.model = set.apply("model", &base.model)?;
    base.geometry = set.apply("geometry", &base.geometry)?;
    base.muscles = set.apply("muscles", &base.muscles)?;
    base.input = match &base.input {
        InputConfig::Pattern(s) => InputConfig::Pattern(set.apply("pattern", s)?),
        InputConfig::Network(s) => InputConfig::Network(set.apply("network", s)?),
        InputConfig::Paired(a, b) => InputConfig::Paired(a.clone(), b.clone()),
    };
    Ok((spec, base))
}

/// An existing results file, read and checked against a [`Plan`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckedResults {
    /// Valid rows by run index (text without newline).
    pub rows: std::collections::BTreeMap<usize, String>,
    /// Rows that are not valid rows of the plan: (line, reason). Their runs
    /// are rerun by a resume; merge reports them.
    pub invalid: Vec<(usize, String)>,
    /// The last line had no newline (a writer killed or still writing):
    /// ignored, its run counted as missing.
    pub partial_tail: bool,
}

impl CheckedResults {
    /// The first five invalid rows as `line L: why`, and how many more.
    pub fn describe_invalid(&self) -> String {
        let mut parts: Vec<String> = self
            .invalid
            .iter()
            .take(5)
            .map(|(line, why)| format!("line {line}: {why}"))
            .collect();
        if self.invalid.len() > 5 {
            parts.push(format!("and {} more", self.invalid.len() - 5));
        }
        parts.join("; ")
    }
}

/// The text of a results file: the header and `rows` in run order.
pub fn results_text(header: &str, rows: &std::collections::BTreeMap<usize, String>) -> String {
    let mut text = format!("{header}\n");
    for row in rows.values() {
        text.push_str(row);
        text.push('\n');
    }
    text
}

/// A metric column's name without its pattern's prefix and its criterion:
/// `proctolin.cycles` is `cycles`, `holds@0.5` is `holds`.
fn bare_name(name: &str) -> &str {
    let name = name.split('@').next().unwrap_or(name);
    name.rsplit('.').next().unwrap_or(name)
}

/// Whether `v` is a valid value of the metric column `bare` (its name
/// without a pattern's prefix), or else what the column holds.
fn check_cell(bare: &str, v: &str) -> Result<(), &'static str> {
    let (ok, kind) = match bare {
        "complete" | "holds" => (matches!(v, "true" | "false"), "true or false"),
        "cycles" | "steps" | "rhs_evals" | "cut_and_grind" | "squeeze" | "other" => {
            (v.is_empty() || v.parse::<u64>().is_ok(), "a count")
        }
        "error" => (true, ""),
        "solver" => (
            v.is_empty()
                || v.split_once(' ').is_some_and(|(k, x)| {
                    matches!(k, "rk4" | "adaptive" | "rosenbrock") && x.parse::<f64>().is_ok()
                }),
            "a solver setting (`rosenbrock 2e-4`)",
        ),
        _ => (
            v.is_empty() || v.parse::<f64>().is_ok_and(f64::is_finite),
            "a finite number",
        ),
    };
    if ok { Ok(()) } else { Err(kind) }
}

/// Whether a field is a plan fingerprint (16 hex digits).
fn is_fingerprint(field: &str) -> bool {
    field.len() == 16 && field.bytes().all(|b| b.is_ascii_hexdigit())
}

/// The complete lines of a results file (numbered from 1) and whether an
/// unfinished last line (no newline) was left out.
fn complete_lines(text: &str) -> (impl Iterator<Item = (usize, &str)>, bool) {
    let complete_len = text.rfind('\n').map_or(0, |i| i + 1);
    let lines = text[..complete_len]
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l));
    (lines, complete_len < text.len())
}

impl CheckedResults {
    /// Reads a results file's text without its sweep plan (merge with
    /// `--expect total`): rows are checked for the header's field count, a
    /// run index below `total` and a plan fingerprint; their values cannot
    /// be checked. The same run twice with different rows is an error.
    pub fn without_plan(file: &str, text: &str, total: usize) -> Result<Self, ModelError> {
        let (mut lines, partial_tail) = complete_lines(text);
        let mut out = Self {
            partial_tail,
            ..Self::default()
        };
        let Some((_, header)) = lines.next() else {
            return Ok(out);
        };
        let width = header.split(',').count();
        for (line_no, line) in lines {
            let fields: Vec<&str> = line.split(',').collect();
            let fp = fields.last().copied().unwrap_or("");
            let reason = if fields.len() != width {
                format!("{} fields, expected {width}", fields.len())
            } else if !is_fingerprint(fp) {
                format!("`{fp}` is not a plan fingerprint")
            } else {
                match fields[0].parse::<usize>() {
                    Ok(i) if i < total => {
                        if out
                            .rows
                            .insert(i, line.to_owned())
                            .is_some_and(|p| p != line)
                        {
                            return Err(invalid(
                                &format!("{file}:{line_no}"),
                                "run",
                                i,
                                "appears twice with different values",
                            ));
                        }
                        continue;
                    }
                    _ => format!("`{}` is not a run index below {total}", fields[0]),
                }
            };
            out.invalid.push((line_no, reason));
        }
        Ok(out)
    }
}

/// Refuses, before the first run, a range whose bounds make the model or
/// the pattern invalid (a `factor = [-2, -1]` of a speed, a `factor = [0,
/// x]` of a strength): every parameter is set to its lowest and its highest
/// value, the others at their base values, and the configs are built and
/// validated as a run would. (Combinations inside the ranges are not tried:
/// a run that fails there is reported in its row.)
fn check_bounds(file: &str, spec: &SweepSpec, base: &BaseConfigs) -> Result<(), ModelError> {
    let at_base = base_values(spec, base)?;
    for (k, p) in spec.parameters.iter().enumerate() {
        let (lo, hi) = match (&p.values, p.range) {
            (Some(v), _) if !v.is_empty() => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            (_, Some([a, b])) => (a, b),
            _ => continue,
        };
        for (bound, v) in [("lowest", lo), ("highest", hi)] {
            let mut values = at_base.clone();
            values[k] = v;
            let set = spec.overrides(&values);
            let checked = point_model(spec, base, &set).and_then(|_| match &base.input {
                InputConfig::Pattern(src) | InputConfig::Paired(src, _) => {
                    let input = set.apply("pattern", src)?;
                    let pattern: BurstPattern = parse_toml(&input.name, &input.text)?;
                    pattern.validate(&input.name)
                }
                InputConfig::Network(_) => Ok(()),
            });
            if let Err(e) = checked {
                return Err(invalid(
                    file,
                    &format!("parameter {}", p.path),
                    v,
                    &format!(
                        "is the {bound} value of this range, and no run can be made there \
                         (the others at their base values): {e}; narrow the range"
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl Plan {
    /// Checks the sweep's size against `limits` before materialising any
    /// run, then builds the plan; errors name `file`.
    pub fn new(
        file: &str,
        spec: SweepSpec,
        base: BaseConfigs,
        limits: &crate::limits::Limits,
    ) -> Result<Self, ModelError> {
        spec.validate(file)?;
        let spec = spec.resolved(file, &base)?;
        let row_bytes = 24.0 * (spec.parameters.len() + spec.metric_names().len()) as f64 + 20.0;
        limits.check_sweep(spec.run_count(), spec.duration, row_bytes)?;
        limits.check_duration(spec.duration, &format!("`duration` of each run in {file}"))?;
        check_run_cost(&spec, &base, limits)?;
        check_bounds(file, &spec, &base)?;
        let runs = spec.runs();
        let spec_text =
            toml::to_string(&spec).map_err(|e| invalid(file, "", "", &e.to_string()))?;
        let mut parts = vec![
            env!("CARGO_PKG_VERSION"),
            &spec_text,
            &base.model.text,
            &base.geometry.text,
            &base.muscles.text,
        ];
        parts.extend(base.input.texts());
        let fingerprint = format!("{:016x}", crate::model::fnv1a(&parts));
        Ok(Self {
            spec,
            base,
            runs,
            fingerprint,
        })
    }

    /// The header of the results file.
    pub fn header(&self) -> String {
        format!("{},{PLAN_COLUMN}", self.spec.header())
    }

    /// Runs run `index` and formats its row (no newline).
    pub fn row(&self, index: usize) -> String {
        self.row_with(index, None)
    }

    /// [`Plan::row`], every observation also given to `sink`.
    pub fn row_with(&self, index: usize, sink: Sink<'_>) -> String {
        let mut row = run_point_with(&self.spec, &self.base, index, &self.runs[index], sink);
        row.push(',');
        row.push_str(&self.fingerprint);
        row
    }

    /// The base model (every parameter at its base value) with the sweep's solver.
    pub fn base_model(&self) -> Result<MillModel, ModelError> {
        let b = &self.base;
        load_model(&self.spec, &b.model, &b.geometry, &b.muscles)
    }

    /// The solver setting every run starts at.
    pub fn solver(&self) -> Result<SolverConfig, ModelError> {
        Ok(*self.base_model()?.solver())
    }

    /// Checks one line of a results file: the run index it is a valid row
    /// of, or why it is not one. `shard`: `(i, n)`, rows must have
    /// `index % n == i`. A row of another plan is `Err(Ok(fingerprint))`.
    fn check_row(
        &self,
        line: &str,
        shard: (usize, usize),
    ) -> Result<usize, Result<String, String>> {
        let fields: Vec<&str> = line.split(',').collect();
        let np = self.spec.parameters.len();
        let names = self.spec.metric_names();
        let expected = 1 + np + names.len() + 1;
        if fields.len() != expected {
            return Err(Err(format!("{} fields, expected {expected}", fields.len())));
        }
        let plan = fields[expected - 1];
        if plan != self.fingerprint {
            if is_fingerprint(plan) {
                return Err(Ok(plan.to_owned()));
            }
            return Err(Err(format!("`{plan}` is not a plan fingerprint")));
        }
        let index: usize = fields[0]
            .parse()
            .map_err(|_| Err(format!("`{}` is not a run index", fields[0])))?;
        if index >= self.runs.len() {
            return Err(Err(format!(
                "run index {index} is out of range (the plan has {} runs)",
                self.runs.len()
            )));
        }
        if index % shard.1 != shard.0 {
            return Err(Err(format!(
                "run {index} does not belong to shard {}/{}",
                shard.0, shard.1
            )));
        }
        for (k, v) in self.runs[index].iter().enumerate() {
            if fields[1 + k] != format!("{v:?}") {
                return Err(Err(format!(
                    "{} = {} is not the plan's value {v:?} for run {index}",
                    self.spec.parameters[k].path,
                    fields[1 + k]
                )));
            }
        }
        for (name, v) in names.iter().zip(&fields[1 + np..]) {
            let bare = bare_name(name);
            check_cell(bare, v).map_err(|kind| Err(format!("{name} = `{v}` is not {kind}")))?;
        }
        // `complete` and the metrics agree: a run that did not complete has
        // no metrics and says why; one that did has no error.
        for group in fields[1 + np..]
            .chunks(METRICS.len())
            .take(self.spec.labels().len().max(1))
        {
            if group.len() < METRICS.len() {
                break;
            }
            let (complete, error) = (group[0], group[METRICS.len() - 1]);
            let metrics = &group[2..METRICS.len() - 3];
            if complete == "false" && metrics.iter().any(|m| !m.is_empty()) {
                return Err(Err(
                    "says complete = false but carries metrics (a run that did not complete has none)"
                        .into(),
                ));
            }
            if complete == "false" && error.is_empty() {
                return Err(Err("says complete = false but gives no error".into()));
            }
            if complete == "true" && !error.is_empty() {
                return Err(Err("says complete = true but carries an error".into()));
            }
        }
        Ok(index)
    }

    /// Of the valid rows `rows` of this plan, how many record a run that
    /// failed (did not complete, for either pattern of a pair), and the
    /// first failure's reason.
    pub fn failures<'r>(&self, rows: impl IntoIterator<Item = &'r str>) -> (usize, Option<String>) {
        let np = self.spec.parameters.len();
        let groups = self.spec.labels().len().max(1);
        let mut count = 0;
        let mut first = None;
        for row in rows {
            let fields: Vec<&str> = row.split(',').collect();
            let Some(cells) = fields.get(1 + np..) else {
                continue;
            };
            let failed = cells
                .chunks(METRICS.len())
                .take(groups)
                .find(|g| g.len() == METRICS.len() && g[0] == "false");
            if let Some(g) = failed {
                count += 1;
                first.get_or_insert_with(|| g[METRICS.len() - 1].to_owned());
            }
        }
        (count, first)
    }

    /// Reads a results file's text (named `file`) for shard `(i, n)`
    /// (`(0, 1)`: the whole sweep). Refuses a file with another header or
    /// rows of another plan; collects every other bad row; never changes
    /// the file (the caller decides what to write).
    pub fn check_results(
        &self,
        file: &str,
        text: &str,
        shard: (usize, usize),
    ) -> Result<CheckedResults, ModelError> {
        let (mut lines, partial_tail) = complete_lines(text);
        let mut out = CheckedResults {
            partial_tail,
            ..CheckedResults::default()
        };
        let header = self.header();
        match lines.next() {
            None => return Ok(out),
            Some((_, h)) if h == header => {}
            Some((_, h)) => {
                return Err(invalid(
                    file,
                    "header",
                    h,
                    &format!(
                        "is not this sweep's header `{header}` (another sweep's results, or a file of an older version)"
                    ),
                ));
            }
        }
        let mut seen: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
        for (line_no, line) in lines {
            match self.check_row(line, shard) {
                Ok(index) => match out.rows.get(&index) {
                    Some(prev) if prev == line => {}
                    Some(_) => {
                        out.invalid.push((
                            line_no,
                            format!(
                                "run {index} appears again with other values (first on line {})",
                                seen.get(&index).copied().unwrap_or(0)
                            ),
                        ));
                        out.rows.remove(&index);
                    }
                    None => {
                        seen.insert(index, line_no);
                        out.rows.insert(index, line.to_owned());
                    }
                },
                Err(Ok(other)) => {
                    return Err(invalid(
                        &format!("{file}:{line_no}"),
                        PLAN_COLUMN,
                        other,
                        &format!(
                            "this row was written by another sweep plan than this one ({}): the sweep file, \
                             the model files or the program version changed since; move the file away or \
                             write to another --out",
                            self.fingerprint
                        ),
                    ));
                }
                Err(Err(reason)) => out.invalid.push((line_no, reason)),
            }
        }
        Ok(out)
    }

    /// The runs of shard `(i, n)`.
    pub fn shard_runs(&self, shard: (usize, usize)) -> impl Iterator<Item = usize> + '_ {
        (0..self.runs.len()).filter(move |i| i % shard.1 == shard.0)
    }
}

impl SweepSpec {
    /// The number of runs, computed without building them (a float, so that
    /// an absurd design is counted, not overflowed).
    pub fn run_count(&self) -> f64 {
        match self.design {
            Design::Grid => self
                .parameters
                .iter()
                .map(|p| match (&p.values, p.steps) {
                    (Some(v), _) => v.len() as f64,
                    (None, Some(n)) => n as f64,
                    _ => 0.0,
                })
                .product(),
            Design::Lhs => self.samples.unwrap_or(0) as f64,
            Design::Sobol => self.samples.unwrap_or(0) as f64 * (self.parameters.len() + 2) as f64,
            Design::Morris => self.samples.unwrap_or(0) as f64 * (self.parameters.len() + 1) as f64,
        }
    }
}

/// What a sweep's design says about one metric.
#[derive(Debug, Clone, PartialEq)]
pub enum Indices {
    /// Sobol first-order and total indices (Sobol design).
    Sobol(gsa::SobolIndices),
    /// Morris screening measures (Morris design).
    Morris(gsa::MorrisEffects),
    /// Partial rank correlations (LHS design).
    Prcc(gsa::Prcc),
}

/// The indices of one metric over a finished sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// The metric (a results column).
    pub metric: String,
    /// The parameters, in order.
    pub parameters: Vec<String>,
    /// Runs whose metric entered the estimate.
    pub runs_used: usize,
    /// Runs without a value of the metric (no steady cycle, failed): left
    /// out of a PRCC; a Sobol or Morris analysis refuses them.
    pub runs_missing: usize,
    /// The indices.
    pub indices: Indices,
}

impl Plan {
    /// Checks, before any run, that `metric` can be analysed for this
    /// plan's design (an lhs, sobol or morris design; a numeric results
    /// column); its column among the metrics.
    pub fn analysable(&self, file: &str, metric: &str) -> Result<usize, ModelError> {
        if !matches!(
            self.spec.design,
            Design::Lhs | Design::Sobol | Design::Morris
        ) {
            return Err(invalid(
                file,
                "design",
                format!("{:?}", self.spec.design),
                "indices come from lhs (PRCC), sobol or morris designs; a grid has none",
            ));
        }
        let names = self.spec.metric_names();
        let numeric: Vec<&str> = names
            .iter()
            .map(String::as_str)
            .filter(|n| !matches!(bare_name(n), "complete" | "error" | "solver"))
            .collect();
        names
            .iter()
            .position(|m| m == metric)
            .filter(|_| numeric.contains(&metric))
            .ok_or_else(|| {
                invalid(
                    file,
                    "metric",
                    metric,
                    &format!("must be a numeric results column: {}", numeric.join(", ")),
                )
            })
    }

    /// The indices of `metric` from `rows` (every run of the plan, as
    /// [`Plan::check_results`] returns them); `bootstrap` resamples for the
    /// intervals (seeded by the sweep's seed). Errors name `file`, the sweep.
    pub fn analyse(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
    ) -> Result<Analysis, ModelError> {
        self.analyse_with(file, rows, metric, bootstrap, false)
    }

    /// [`Plan::analyse`] of a metric defined at some runs only (the effect
    /// of a pair, where both patterns chew): a Sobol design is estimated
    /// over its complete base rows, and `runs_missing` counts the runs of
    /// the base rows left out.
    pub fn analyse_where_defined(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
    ) -> Result<Analysis, ModelError> {
        self.analyse_with(file, rows, metric, bootstrap, true)
    }

    fn analyse_with(
        &self,
        file: &str,
        rows: &std::collections::BTreeMap<usize, String>,
        metric: &str,
        bootstrap: usize,
        complete_rows: bool,
    ) -> Result<Analysis, ModelError> {
        let spec = &self.spec;
        let np = spec.parameters.len();
        let col = self.analysable(file, metric)?;
        let total = self.runs.len();
        if rows.len() != total {
            return Err(invalid(
                file,
                "runs",
                rows.len(),
                &format!(
                    "the sweep has {total} runs; finish it (--resume) or merge its shards first"
                ),
            ));
        }
        let values: Vec<Option<f64>> = rows
            .values()
            .map(|row| {
                row.split(',')
                    .nth(1 + np + col)
                    .and_then(|v| match v {
                        "true" => Some(1.0),
                        "false" => Some(0.0),
                        v => v.parse::<f64>().ok(),
                    })
                    .filter(|v| v.is_finite())
            })
            .collect();
        let missing: Vec<usize> = values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_none())
            .map(|(i, _)| i)
            .collect();
        let gsa_err = |e: gsa::GsaError| invalid(file, metric, "", &e.to_string());
        let need_all = || -> Result<Vec<f64>, ModelError> {
            if let Some(first) = missing.first() {
                let shown: Vec<String> = missing.iter().take(8).map(|i| i.to_string()).collect();
                return Err(invalid(
                    file,
                    metric,
                    "",
                    &format!(
                        "{} of {total} runs have no value (no steady cycle, or failed; first: run {first}; runs {}{}); \
                         a {:?} analysis needs every point: narrow the ranges, or analyse another metric",
                        missing.len(),
                        shown.join(", "),
                        if missing.len() > 8 { ", ..." } else { "" },
                        spec.design
                    ),
                ));
            }
            Ok(values.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        };
        let mut left_out = missing.len();
        let indices = match (spec.design, spec.unit_design()) {
            (Design::Sobol, Some(UnitDesign::Sobol(d))) if complete_rows => {
                let y: Vec<f64> = values.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
                let (s, used) =
                    gsa::sobol_indices_complete(&d, &y, bootstrap, spec.seed).map_err(gsa_err)?;
                left_out = (d.base_rows() - used) * (d.inputs() + 2);
                Indices::Sobol(s)
            }
            (Design::Sobol, Some(UnitDesign::Sobol(d))) => Indices::Sobol(
                gsa::sobol_indices(&d, &need_all()?, bootstrap, spec.seed).map_err(gsa_err)?,
            ),
            (Design::Morris, Some(UnitDesign::Morris(d))) => Indices::Morris(
                gsa::morris_effects(&d, &need_all()?, bootstrap, spec.seed).map_err(gsa_err)?,
            ),
            (Design::Lhs, _) => {
                let (x, y): (Vec<Vec<f64>>, Vec<f64>) = self
                    .runs
                    .iter()
                    .zip(&values)
                    .filter_map(|(r, v)| v.map(|v| (r.clone(), v)))
                    .unzip();
                Indices::Prcc(
                    gsa::prcc_bootstrap(&x, &y, bootstrap.min(PRCC_RESAMPLES), spec.seed)
                        .map_err(gsa_err)?,
                )
            }
            _ => {
                return Err(invalid(
                    file,
                    "design",
                    format!("{:?}", spec.design),
                    "indices come from lhs (PRCC), sobol or morris designs; a grid has none",
                ));
            }
        };
        Ok(Analysis {
            metric: metric.to_owned(),
            parameters: spec.parameters.iter().map(|p| p.path.clone()).collect(),
            runs_used: total - left_out,
            runs_missing: left_out,
            indices,
        })
    }
}

/// One kind of index of every parameter: its name, and per parameter the
/// value with its 95 % interval (`None` where the method gives none).
pub type IndexColumn = (&'static str, Vec<(f64, Option<[f64; 2]>)>);

impl Analysis {
    /// Per parameter, the named indices with their 95 % intervals (`None`
    /// where the method gives none: never a copy of the value).
    pub fn entries(&self) -> Vec<IndexColumn> {
        // An interval collapsed onto its value (no resamples) is no interval.
        let with = |v: &[f64], ci: &[[f64; 2]]| -> Vec<(f64, Option<[f64; 2]>)> {
            v.iter()
                .enumerate()
                .map(|(i, x)| (*x, ci.get(i).copied().filter(|c| c[0] != c[1])))
                .collect()
        };
        let bare = |v: &[f64]| with(v, &[]);
        match &self.indices {
            Indices::Sobol(s) => vec![
                ("S1", with(&s.first, &s.first_ci)),
                ("ST", with(&s.total, &s.total_ci)),
            ],
            Indices::Morris(m) => vec![
                ("mu*", with(&m.mu_star, &m.mu_star_ci)),
                ("mu", bare(&m.mu)),
                ("sigma", bare(&m.sigma)),
            ],
            Indices::Prcc(p) => vec![("PRCC", with(&p.r, &p.ci)), ("p", bare(&p.p))],
        }
    }

    /// The indices as rows `metric,parameter,index,value,ci_low,ci_high`
    /// (the interval's cells empty where the method gives none).
    pub fn csv_rows(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, vals) in self.entries() {
            for (p, (v, ci)) in self.parameters.iter().zip(vals) {
                let ci = ci.map_or(",".to_owned(), |c| format!("{:?},{:?}", c[0], c[1]));
                out.push(format!("{},{p},{name},{v:?},{ci}", self.metric));
            }
        }
        out
    }

    /// A text table, parameters ranked by the first index's size.
    pub fn table(&self) -> String {
        let entries = self.entries();
        let mut order: Vec<usize> = (0..self.parameters.len()).collect();
        let key = |i: usize| match &self.indices {
            Indices::Sobol(s) => s.total[i].abs(),
            _ => entries[0].1[i].0.abs(),
        };
        order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
        let method = match &self.indices {
            Indices::Sobol(_) => "Sobol indices (95 % bootstrap intervals), ranked by ST",
            Indices::Morris(_) => {
                "Morris screening (mu* with its 95 % bootstrap interval), ranked by mu*"
            }
            Indices::Prcc(_) => "partial rank correlation and its p-value, ranked by |PRCC|",
        };
        let mut out = format!(
            "{}: {method}; {} runs{}\n{:<36}",
            self.metric,
            self.runs_used,
            if self.runs_missing > 0 {
                format!(" ({} without a value left out)", self.runs_missing)
            } else {
                String::new()
            },
            "parameter"
        );
        for (name, _) in &entries {
            out.push_str(&format!(" {name:>24}"));
        }
        out.push('\n');
        for i in order {
            out.push_str(&format!("{:<36}", self.parameters[i]));
            for (_, vals) in &entries {
                let (v, ci) = vals[i];
                let cell = match ci {
                    None => format!("{v:.4}"),
                    Some(c) => format!("{v:.3} [{:.3}, {:.3}]", c[0], c[1]),
                };
                out.push_str(&format!(" {cell:>24}"));
            }
            out.push('\n');
        }
        out
    }
}
