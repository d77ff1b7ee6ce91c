//! The one CSV reader and writer of gastric-mill.
//!
//! Every table the project reads (spike times, tension traces, trajectories,
//! network rates, sweep results) is a header and rows: [`Table::parse`] reads
//! one on the `csv` crate (quoted fields, a byte-order mark, blank lines and
//! `#` comment lines as a spreadsheet or a script writes them), and every
//! error names the file, the line, the column and the rule broken
//! ([`TableError`]). [`write`] is the inverse for tables of numbers and text:
//! fields that need quotes get them, so what [`write`] writes [`Table::parse`]
//! reads back field for field.
//!
//! One dialect for all: fields are trimmed, a row must have the header's
//! width, line numbers count from 1 as an editor shows them.

use std::fmt::Display;

/// Why a table could not be read. Every variant names the file (`file`,
/// as the caller calls it) and, where there is one, the line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TableError {
    /// No header: the file is empty, blank or only comments.
    #[error("{file}: empty file: expected the header `{expected}`")]
    Empty {
        /// The file.
        file: String,
        /// The header a caller expects, for the message.
        expected: String,
    },
    /// A column the caller needs is not in the header.
    #[error("{file}:{line}: missing column `{column}` in the header `{header}`")]
    MissingColumn {
        /// The file.
        file: String,
        /// The header's line.
        line: usize,
        /// The column asked for.
        column: String,
        /// The header as read.
        header: String,
    },
    /// A column the caller does not know.
    #[error("{file}:{line}: unknown column `{column}` (expected {allowed})")]
    UnknownColumn {
        /// The file.
        file: String,
        /// The header's line.
        line: usize,
        /// The column found.
        column: String,
        /// The columns allowed, for the message.
        allowed: String,
    },
    /// A row with more or fewer fields than the header.
    #[error("{file}:{line}: expected {expected} fields (the header's), found {found}")]
    Width {
        /// The file.
        file: String,
        /// The row's line.
        line: usize,
        /// The header's width.
        expected: usize,
        /// The row's.
        found: usize,
    },
    /// A field that should be a number is not one.
    #[error("{file}:{line}: column `{column}`: `{value}` is not a number")]
    NotANumber {
        /// The file.
        file: String,
        /// The row's line.
        line: usize,
        /// The column's name.
        column: String,
        /// The field as read.
        value: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{file}:{line}: column `{column}`: {value} is not a finite number")]
    NotFinite {
        /// The file.
        file: String,
        /// The row's line.
        line: usize,
        /// The column's name.
        column: String,
        /// The field as read.
        value: String,
    },
    /// Not CSV at all (invalid UTF-8, a quote left open).
    #[error("{file}:{line}: not a CSV row: {message}")]
    Malformed {
        /// The file.
        file: String,
        /// Where the reader stopped.
        line: usize,
        /// The csv crate's reason.
        message: String,
    },
    /// A rule of the caller's (times must increase, a name must be known).
    #[error("{file}:{line}: {rule}")]
    Rule {
        /// The file.
        file: String,
        /// The row's line.
        line: usize,
        /// The rule broken, in words.
        rule: String,
    },
}

impl TableError {
    /// The file the error is in.
    pub fn file(&self) -> &str {
        match self {
            Self::Empty { file, .. }
            | Self::MissingColumn { file, .. }
            | Self::UnknownColumn { file, .. }
            | Self::Width { file, .. }
            | Self::NotANumber { file, .. }
            | Self::NotFinite { file, .. }
            | Self::Malformed { file, .. }
            | Self::Rule { file, .. } => file,
        }
    }

    /// The line the error is on (none for an empty file).
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Empty { .. } => None,
            Self::MissingColumn { line, .. }
            | Self::UnknownColumn { line, .. }
            | Self::Width { line, .. }
            | Self::NotANumber { line, .. }
            | Self::NotFinite { line, .. }
            | Self::Malformed { line, .. }
            | Self::Rule { line, .. } => Some(*line),
        }
    }
}

/// One row of a [`Table`]: its fields and where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    line: usize,
    byte: usize,
    fields: csv::StringRecord,
}

impl Row {
    /// The line the row starts on (from 1).
    pub fn line(&self) -> usize {
        self.line
    }

    /// Field `k` (trimmed), `""` past the end.
    pub fn get(&self, k: usize) -> &str {
        self.fields.get(k).unwrap_or("")
    }

    /// The fields, trimmed.
    pub fn fields(&self) -> impl Iterator<Item = &str> {
        self.fields.iter()
    }

    /// How many fields the row has.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Whether the row has no field (never, for a row [`Table::parse`] keeps).
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }
}

/// A CSV text with its header read; [`Table::rows`] reads the rows, one at
/// a time (a trajectory can be gigabytes: nothing is held but the row).
#[derive(Debug, Clone, PartialEq)]
pub struct Table<'t> {
    source: String,
    text: &'t str,
    header_line: usize,
    columns: Vec<String>,
    /// Where the rows start: (line, byte).
    body: (usize, usize),
}

fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes())
}

/// A line of blanks trims to one empty field: not a row.
fn blank(r: &csv::StringRecord) -> bool {
    r.len() == 1 && r[0].is_empty()
}

impl<'t> Table<'t> {
    /// Reads the header of `text` (the file `source`, named in every
    /// error): its first record. `expected` is the header a caller wants,
    /// quoted when the file has none.
    pub fn parse(source: &str, text: &'t str, expected: &str) -> Result<Self, TableError> {
        let mut rd = reader(text);
        let mut header = csv::StringRecord::new();
        loop {
            let more = rd
                .read_record(&mut header)
                .map_err(|e| TableError::Malformed {
                    file: source.to_owned(),
                    line: e.position().map_or(0, |p| p.line() as usize),
                    message: e.to_string(),
                })?;
            if !more {
                return Err(TableError::Empty {
                    file: source.to_owned(),
                    expected: expected.to_owned(),
                });
            }
            if !blank(&header) {
                break;
            }
        }
        let (header_line, _) = locate(text, (1, 0), &header);
        let p = rd.position();
        Ok(Self {
            source: source.to_owned(),
            text,
            header_line,
            columns: header.iter().map(str::to_owned).collect(),
            body: (p.line() as usize, p.byte() as usize),
        })
    }

    /// The rows after the header, in file order. A row not as wide as the
    /// header is an error and the rows go on after it (a caller may collect
    /// bad rows); text that is not CSV ends them.
    pub fn rows(&self) -> Rows<'_, 't> {
        Rows {
            table: self,
            reader: reader(self.text.get(self.body.1..).unwrap_or("")),
            record: csv::StringRecord::new(),
            failed: false,
        }
    }

    /// The file's name as the caller gave it.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The header's line (from 1).
    pub fn header_line(&self) -> usize {
        self.header_line
    }

    /// The header's column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The index of column `name`, if the header has it.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The index of column `name`; an error naming the header if it is missing.
    pub fn column(&self, name: &str) -> Result<usize, TableError> {
        self.find(name).ok_or_else(|| TableError::MissingColumn {
            file: self.source.clone(),
            line: self.header_line,
            column: name.to_owned(),
            header: self.columns.join(","),
        })
    }

    /// Refuses a header with a column outside `allowed`.
    pub fn only_columns(&self, allowed: &[&str]) -> Result<(), TableError> {
        match self.columns.iter().find(|c| !allowed.contains(&c.as_str())) {
            Some(c) => Err(TableError::UnknownColumn {
                file: self.source.clone(),
                line: self.header_line,
                column: c.clone(),
                allowed: allowed.join(", "),
            }),
            None => Ok(()),
        }
    }

    /// Field `k` of `row` as a number (`NaN`, `inf` allowed).
    pub fn number(&self, row: &Row, k: usize) -> Result<f64, TableError> {
        let v = row.get(k);
        v.parse().map_err(|_| TableError::NotANumber {
            file: self.source.clone(),
            line: row.line,
            column: self.column_name(k),
            value: v.to_owned(),
        })
    }

    /// Field `k` of `row` as a finite number.
    pub fn finite(&self, row: &Row, k: usize) -> Result<f64, TableError> {
        let v = self.number(row, k)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(TableError::NotFinite {
                file: self.source.clone(),
                line: row.line,
                column: self.column_name(k),
                value: row.get(k).to_owned(),
            })
        }
    }

    /// An error for a rule of the caller's broken at `line`.
    pub fn rule(&self, line: usize, rule: impl Display) -> TableError {
        TableError::Rule {
            file: self.source.clone(),
            line,
            rule: rule.to_string(),
        }
    }

    /// The text of `row`'s line as the file has it (untrimmed, without the
    /// line break): for formats that keep rows as written.
    pub fn raw(&self, row: &Row) -> &'t str {
        let rest = self.text.get(row.byte..).unwrap_or("");
        let end = rest.find('\n').unwrap_or(rest.len());
        rest[..end].strip_suffix('\r').unwrap_or(&rest[..end])
    }

    fn column_name(&self, k: usize) -> String {
        self.columns
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("#{}", k + 1))
    }
}

/// The line and byte a record starts on in `text`, for a reader that
/// started at `from` (line, byte) of it. The csv crate gives the position
/// where it began reading, before the blank lines, comment lines and
/// byte-order mark it skipped: step over those as it did.
fn locate(text: &str, from: (usize, usize), r: &csv::StringRecord) -> (usize, usize) {
    let Some(p) = r.position() else {
        return (0, 0);
    };
    let (mut line, mut byte) = (from.0 + p.line() as usize - 1, from.1 + p.byte() as usize);
    if byte == 0 && text.starts_with('\u{feff}') {
        byte = '\u{feff}'.len_utf8();
    }
    // Only a skipped line is scanned to its end: a row costs one look at
    // its first bytes.
    while let Some(rest) = text.get(byte..) {
        let skipped = rest.starts_with('\n') || rest.starts_with("\r\n") || rest.starts_with('#');
        if !skipped {
            break;
        }
        let Some(end) = rest.find('\n') else {
            break;
        };
        byte += end + 1;
        line += 1;
    }
    (line, byte)
}

/// The rows of a [`Table`], read one at a time.
#[derive(Debug)]
pub struct Rows<'a, 't> {
    table: &'a Table<'t>,
    reader: csv::Reader<&'t [u8]>,
    record: csv::StringRecord,
    failed: bool,
}

impl Iterator for Rows<'_, '_> {
    type Item = Result<Row, TableError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let t = self.table;
        loop {
            match self.reader.read_record(&mut self.record) {
                Ok(false) => return None,
                Ok(true) if blank(&self.record) => continue,
                Ok(true) => break,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(TableError::Malformed {
                        file: t.source.clone(),
                        line: t.body.0 + e.position().map_or(1, |p| p.line() as usize) - 1,
                        message: e.to_string(),
                    }));
                }
            }
        }
        let (line, byte) = locate(t.text, t.body, &self.record);
        if self.record.len() != t.columns.len() {
            return Some(Err(TableError::Width {
                file: t.source.clone(),
                line,
                expected: t.columns.len(),
                found: self.record.len(),
            }));
        }
        Some(Ok(Row {
            line,
            byte,
            fields: self.record.clone(),
        }))
    }
}

/// One field of a row to [`write`]: a number (written shortest round-trip,
/// as Rust's `{:?}` does) or a text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Field<'a> {
    /// A number.
    Num(f64),
    /// A text, quoted if it needs quotes.
    Text(&'a str),
}

impl From<f64> for Field<'_> {
    fn from(v: f64) -> Self {
        Self::Num(v)
    }
}

impl<'a> From<&'a String> for Field<'a> {
    fn from(v: &'a String) -> Self {
        Self::Text(v)
    }
}

impl<'a> From<&'a str> for Field<'a> {
    fn from(v: &'a str) -> Self {
        Self::Text(v)
    }
}

/// A CSV text from a header and rows (each as wide as the header), every
/// line ending in `\n`; [`Table::parse`] reads it back.
pub fn write<'a, R, F>(columns: &[&str], rows: R) -> String
where
    R: IntoIterator,
    R::Item: IntoIterator<Item = F>,
    F: Into<Field<'a>>,
{
    let mut w = csv::WriterBuilder::new()
        .comment(Some(b'#'))
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let mut record = csv::ByteRecord::new();
    let mut num = String::new();
    let push = |w: &mut csv::Writer<Vec<u8>>, record: &mut csv::ByteRecord| {
        // Writing to a Vec cannot fail.
        let _ = w.write_byte_record(record);
        record.clear();
    };
    record.extend(columns.iter().map(|c| c.as_bytes()));
    push(&mut w, &mut record);
    for row in rows {
        for f in row {
            match f.into() {
                Field::Num(v) => {
                    num.clear();
                    use std::fmt::Write;
                    let _ = write!(num, "{v:?}");
                    record.push_field(num.as_bytes());
                }
                Field::Text(t) => record.push_field(t.as_bytes()),
            }
        }
        push(&mut w, &mut record);
    }
    let bytes = w.into_inner().unwrap_or_default();
    // Every field came from a &str, so the bytes are UTF-8.
    String::from_utf8(bytes).unwrap_or_default()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn all(t: &Table) -> Vec<Row> {
        t.rows().collect::<Result<_, _>>().unwrap()
    }

    #[test]
    fn comments_blank_lines_bom_and_spaces_are_not_rows_and_lines_count_from_one() {
        let text = "\u{feff}# a comment\n\nt, x\n1, 2\n\n# another\n 3 ,4\n";
        let t = Table::parse("f.csv", text, "t,x").unwrap();
        assert_eq!(t.columns(), ["t", "x"]);
        assert_eq!(t.header_line(), 3);
        let rows = all(&t);
        let lines: Vec<usize> = rows.iter().map(Row::line).collect();
        assert_eq!(lines, [4, 7]);
        assert_eq!(t.finite(&rows[1], 0).unwrap(), 3.0);
        assert_eq!(t.raw(&rows[1]), " 3 ,4");
    }

    #[test]
    fn every_error_names_the_file_the_line_and_the_column() {
        let e = Table::parse("f.csv", "# only\n\n", "t,x").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv: empty file: expected the header `t,x`"
        );
        let t = Table::parse("f.csv", "t,x\n1,2\n3\n4,5\n", "t,x").unwrap();
        let e = t.rows().nth(1).unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:3: expected 2 fields (the header's), found 1"
        );
        assert_eq!(t.rows().count(), 3, "the rows go on after a bad one");
        let t = Table::parse("f.csv", "t,x\n1,two\n1,NaN\n", "t,x").unwrap();
        let rows = all(&t);
        let e = t.column("y").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:1: missing column `y` in the header `t,x`"
        );
        let e = t.finite(&rows[0], 1).unwrap_err();
        assert_eq!(e.to_string(), "f.csv:2: column `x`: `two` is not a number");
        assert!(t.number(&rows[1], 1).unwrap().is_nan());
        let e = t.finite(&rows[1], 1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:3: column `x`: NaN is not a finite number"
        );
        let e = t.only_columns(&["t"]).unwrap_err();
        assert_eq!(e.to_string(), "f.csv:1: unknown column `x` (expected t)");
        // A quote left open runs to the end of the file: one field.
        let t = Table::parse("f.csv", "t,x\n\"1,2\n", "t,x").unwrap();
        let e = t.rows().next().unwrap().unwrap_err();
        assert_eq!(e.line(), Some(2));
    }

    #[test]
    fn a_quoted_field_keeps_its_commas() {
        let t = Table::parse("f.csv", "a,b\n\"x, y\",2\n", "a,b").unwrap();
        assert_eq!(all(&t)[0].get(0), "x, y");
    }

    fn text_field() -> impl Strategy<Value = String> {
        // Any printable text, commas, quotes and `#` included, without
        // line breaks; not blank (a blank field trims to "").
        "[ -~]{0,12}".prop_map(|s| s.trim().to_owned())
    }

    proptest! {
        #[test]
        fn what_write_writes_parse_reads_back(
            nums in proptest::collection::vec(
                prop_oneof![any::<f64>(), -1e6f64..1e6], 1..20),
            texts in proptest::collection::vec(text_field(), 1..20),
        ) {
            let rows: Vec<Vec<Field>> = nums
                .iter()
                .zip(&texts)
                .map(|(&v, t)| vec![Field::Text(t), Field::Num(v)])
                .collect();
            let text = write(&["label", "x"], rows);
            let t = Table::parse("w.csv", &text, "label,x").unwrap();
            let rows = all(&t);
            prop_assert_eq!(rows.len(), nums.len().min(texts.len()));
            for ((row, &v), s) in rows.iter().zip(&nums).zip(&texts) {
                let back = t.number(row, 1).unwrap();
                prop_assert!(back == v || (back.is_nan() && v.is_nan()));
                prop_assert_eq!(row.get(0), s.as_str());
            }
        }
    }
}
