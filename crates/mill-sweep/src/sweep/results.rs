//! A sweep's results file read back and checked against its plan.

use super::*;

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
pub(super) fn bare_name(name: &str) -> &str {
    let name = name.split('@').next().unwrap_or(name);
    name.rsplit('.').next().unwrap_or(name)
}

/// What a results column holds: the one place a column's type is decided,
/// for the check of a row and for the typed columns given to callers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// The run index (the first column), never empty.
    Index,
    /// `true` or `false`, never empty.
    Bool,
    /// A count; empty where the run has none (no steady cycle, not set up).
    Count,
    /// A finite number; empty where the run has none.
    Number,
    /// A solver setting (`rosenbrock 2e-4`), or empty.
    Solver,
    /// Any text (the error, the plan's fingerprint).
    Text,
}

impl CellKind {
    /// The kind of the metric column `bare` (its name without a pattern's
    /// prefix).
    pub fn of_metric(bare: &str) -> Self {
        match bare {
            "complete" | "holds" => Self::Bool,
            "cycles" | "steps" | "rhs_evals" | "cut_and_grind" | "squeeze" | "other" => Self::Count,
            "error" => Self::Text,
            "solver" => Self::Solver,
            _ => Self::Number,
        }
    }
}

/// Whether `v` is a valid value of the metric column `bare` (its name
/// without a pattern's prefix), or else what the column holds.
pub(super) fn check_cell(bare: &str, v: &str) -> Result<(), &'static str> {
    let (ok, kind) = match CellKind::of_metric(bare) {
        CellKind::Bool => (matches!(v, "true" | "false"), "true or false"),
        CellKind::Index => (v.parse::<usize>().is_ok(), "a run index"),
        CellKind::Count => (v.is_empty() || v.parse::<u64>().is_ok(), "a count"),
        CellKind::Text => (true, ""),
        CellKind::Solver => (
            v.is_empty()
                || v.split_once(' ').is_some_and(|(k, x)| {
                    matches!(k, "rk4" | "adaptive" | "rosenbrock") && x.parse::<f64>().is_ok()
                }),
            "a solver setting (`rosenbrock 2e-4`)",
        ),
        CellKind::Number => (
            v.is_empty() || v.parse::<f64>().is_ok_and(f64::is_finite),
            "a finite number",
        ),
    };
    if ok { Ok(()) } else { Err(kind) }
}

/// One column of a sweep's results, typed by its [`CellKind`]; `None` where
/// a run has no value (a run without steady cycles has no metrics).
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// The run index.
    Index(Vec<usize>),
    /// A `Bool` column.
    Bool(Vec<bool>),
    /// A `Count` column.
    Count(Vec<Option<u64>>),
    /// A parameter, or a `Number` column.
    Number(Vec<Option<f64>>),
    /// A `Solver` or `Text` column.
    Text(Vec<String>),
}

impl Column {
    fn empty(kind: CellKind) -> Self {
        match kind {
            CellKind::Index => Self::Index(Vec::new()),
            CellKind::Bool => Self::Bool(Vec::new()),
            CellKind::Count => Self::Count(Vec::new()),
            CellKind::Number => Self::Number(Vec::new()),
            CellKind::Solver | CellKind::Text => Self::Text(Vec::new()),
        }
    }

    /// Appends one cell (already checked by the results reader, or written
    /// by this program): what does not parse is absent.
    fn push(&mut self, cell: &str) {
        match self {
            Self::Index(v) => v.push(cell.parse().unwrap_or(usize::MAX)),
            Self::Bool(v) => v.push(cell == "true"),
            Self::Count(v) => v.push(cell.parse().ok()),
            Self::Number(v) => v.push(cell.parse().ok()),
            Self::Text(v) => v.push(cell.to_owned()),
        }
    }
}

/// A sweep's results as typed columns, in header order: what the Python
/// package and any other caller get instead of CSV text.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// The header's names.
    pub names: Vec<String>,
    /// One column per name, each as long as there are rows.
    pub columns: Vec<Column>,
}

impl Columns {
    /// Columns of the given names and kinds, from rows of comma-separated
    /// cells as this program writes them (a cell never holds a comma).
    pub fn from_rows<'r>(
        names: Vec<String>,
        kinds: &[CellKind],
        rows: impl IntoIterator<Item = &'r str>,
    ) -> Self {
        let mut columns: Vec<Column> = kinds.iter().map(|&k| Column::empty(k)).collect();
        for row in rows {
            let mut cells = row.split(',');
            for c in &mut columns {
                c.push(cells.next().unwrap_or(""));
            }
        }
        Self { names, columns }
    }
}

/// Whether a field is a plan fingerprint (16 hex digits).
pub(super) fn is_fingerprint(field: &str) -> bool {
    field.len() == 16 && field.bytes().all(|b| b.is_ascii_hexdigit())
}

/// A results file's table of its complete lines (`None`: no header yet)
/// and whether an unfinished last line (no newline: a run killed while
/// writing) was left out.
pub(super) fn results_table<'t>(
    file: &str,
    text: &'t str,
    expected: &str,
) -> Result<(Option<csv_table::Table<'t>>, bool), SweepError> {
    let complete_len = text.rfind('\n').map_or(0, |i| i + 1);
    let partial = complete_len < text.len();
    match csv_table::Table::parse(file, &text[..complete_len], expected) {
        Err(csv_table::TableError::Empty { .. }) => Ok((None, partial)),
        t => Ok((Some(t?), partial)),
    }
}

/// Calls `each` with every row of a results table as it was written (its
/// fields, its line's text); a row of the wrong width goes to `invalid`.
pub(super) fn visit_rows(
    table: &csv_table::Table,
    invalid: &mut Vec<(usize, String)>,
    mut each: impl FnMut(&csv_table::Row, &str, &mut Vec<(usize, String)>) -> Result<(), SweepError>,
) -> Result<(), SweepError> {
    for row in table.rows() {
        match row {
            Ok(row) => each(&row, table.raw(&row), invalid)?,
            Err(csv_table::TableError::Width {
                line,
                expected,
                found,
                ..
            }) => invalid.push((line, format!("{found} fields, expected {expected}"))),
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

impl CheckedResults {
    /// Reads a results file's text without its sweep plan (merge with
    /// `--expect total`): rows are checked for the header's field count, a
    /// run index below `total` and a plan fingerprint; their values cannot
    /// be checked. The same run twice with different rows is an error.
    pub fn without_plan(file: &str, text: &str, total: usize) -> Result<Self, SweepError> {
        let (table, partial_tail) = results_table(file, text, "run,...")?;
        let mut out = Self {
            partial_tail,
            ..Self::default()
        };
        let Some(table) = table else {
            return Ok(out);
        };
        let rows = &mut out.rows;
        visit_rows(&table, &mut out.invalid, |row, line, bad_rows| {
            let fp = row.get(row.len().saturating_sub(1));
            if !is_fingerprint(fp) {
                bad_rows.push((row.line(), format!("`{fp}` is not a plan fingerprint")));
                return Ok(());
            }
            match row.get(0).parse::<usize>() {
                Ok(i) if i < total => {
                    if rows.insert(i, line.to_owned()).is_some_and(|p| p != line) {
                        return Err(invalid(
                            &format!("{file}:{}", row.line()),
                            "run",
                            i,
                            "appears twice with different values",
                        )
                        .into());
                    }
                }
                _ => bad_rows.push((
                    row.line(),
                    format!("`{}` is not a run index below {total}", row.get(0)),
                )),
            }
            Ok(())
        })?;
        Ok(out)
    }
}
