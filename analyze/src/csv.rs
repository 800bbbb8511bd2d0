//! Reading the small CSV tables of the summary and FSS outputs (their columns:
//! docs/summary-format.md, [`crate::summary_schema`]) and figure data; they are written by
//! [`crate::table::write_csv`].

use std::path::Path;

/// A malformed CSV file: 1-based line, 1-based field where the problem is in one field, and what is
/// wrong. Callers add the file name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line number.
    pub line: usize,
    /// 1-based field number, where the problem is in one field.
    pub column: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// Splits one CSV line into fields: `,`-separated, a field may be quoted (RFC 4180, `""` inside for a
/// quote); unquoted fields are trimmed of spaces. Errors give the 1-based field number.
pub fn split_record(line: &str) -> Result<Vec<String>, (usize, String)> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let number = fields.len() + 1;
        while chars.peek() == Some(&' ') {
            chars.next();
        }
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err((number, "unterminated quoted field".into())),
                }
            }
            while chars.peek() == Some(&' ') {
                chars.next();
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => fields.push(field),
                Some(c) => return Err((number, format!("unexpected {c:?} after a quoted field"))),
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        fields.push(field.trim_end().to_string());
                        return Ok(fields);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
            fields.push(field.trim_end().to_string());
        }
    }
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, quote or line break.
pub fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A CSV table read back: header and rows of strings.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// Records.
    pub rows: Vec<Vec<String>>,
    /// 1-based line number of each record.
    pub lines: Vec<usize>,
    /// Where it came from, for messages.
    pub path: String,
}

impl CsvTable {
    /// Parses CSV `text` (of the file `path`): a leading byte-order mark and blank lines are skipped,
    /// the first line is the header (names non-empty and unique), every later line a record with as
    /// many fields as the header (fields as [`split_record`] splits them).
    pub fn parse(path: &Path, text: &str) -> Result<CsvTable, ParseError> {
        let err = |line, column, message: String| ParseError { line, column, message };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut header: Option<Vec<String>> = None;
        let (mut rows, mut lines) = (Vec::new(), Vec::new());
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            if raw.trim().is_empty() {
                continue;
            }
            let fields = split_record(raw).map_err(|(c, m)| err(line, Some(c), m))?;
            match &header {
                None => {
                    for (i, name) in fields.iter().enumerate() {
                        if name.is_empty() {
                            return Err(err(line, Some(i + 1), "empty column name".into()));
                        }
                        if fields[..i].contains(name) {
                            return Err(err(line, Some(i + 1), format!("column {name} twice")));
                        }
                    }
                    header = Some(fields);
                }
                Some(h) => {
                    if fields.len() != h.len() {
                        return Err(err(line, None, format!("{} fields, the header has {}", fields.len(), h.len())));
                    }
                    rows.push(fields);
                    lines.push(line);
                }
            }
        }
        let header = header.ok_or_else(|| err(1, None, "empty file".into()))?;
        Ok(CsvTable { header, rows, lines, path: path.display().to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_split_on_commas_with_rfc4180_quotes() {
        assert_eq!(split_record(r#"a, "b,""c""" ,,d "#).unwrap(), ["a", r#"b,"c""#, "", "d"]);
        assert_eq!(split_record("").unwrap(), [""]);
        assert_eq!(split_record(r#"x,"open"#).unwrap_err(), (2, "unterminated quoted field".to_string()));
        assert_eq!(split_record(r#""a"b"#).unwrap_err().0, 1);
        assert_eq!(split_record(&quote(r#"b,"c""#)).unwrap(), [r#"b,"c""#]);
    }

    #[test]
    fn a_short_record_names_its_line() {
        let e = CsvTable::parse(Path::new("t.csv"), "a,b\n\n1,2\n3\n").unwrap_err();
        assert_eq!((e.line, e.column), (4, None));
        let t = CsvTable::parse(Path::new("t.csv"), "\u{feff}a,b\n1,\"2,5\"\n").unwrap();
        assert_eq!((t.header.clone(), t.rows.clone(), t.lines.clone()), (vec!["a".into(), "b".into()], vec![vec!["1".to_string(), "2,5".to_string()]], vec![2]));
    }
}
