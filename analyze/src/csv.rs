//! The CSV files read outside polars: the summary and FSS tables as the figures read them (their
//! columns: docs/summary-format.md, [`crate::summary_schema`]), figure data, snapshot maps and
//! manifests; and the writer of figure data. Splitting and quoting are the `csv` crate's (RFC 4180);
//! this module adds the project's rules (below) and errors that name the line and field, which
//! polars' reader does not give.

use std::path::Path;

use csv::{ReaderBuilder, StringRecord, Trim, WriterBuilder};

/// A malformed CSV file: 1-based line, 1-based field where the problem is in one field, and what is
/// wrong; shown as `LINE[:FIELD]: MESSAGE`. Callers add the file name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{line}{}: {message}", column.map(|c| format!(":{c}")).unwrap_or_default())]
pub struct ParseError {
    /// 1-based line number.
    pub line: usize,
    /// 1-based field number, where the problem is in one field.
    pub column: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// Whether lines starting with `#` are comments (manifests) or data (tables, figure data).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Comments {
    /// `#` starts a comment line.
    Hash,
    /// No comment lines.
    None,
}

/// A CSV table read back: header and records.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// Records, each with as many fields as the header; `rows[r][c]` is a `&str`.
    pub rows: Vec<StringRecord>,
    /// 1-based line number of each record.
    pub lines: Vec<usize>,
    /// Where it came from, for messages.
    pub path: String,
}

impl CsvTable {
    /// Parses CSV `text` (of the file `path`). Rules: a leading byte-order mark and blank lines are
    /// skipped, and with [`Comments::Hash`] lines starting with `#`; a quoted field starts with its
    /// quote (RFC 4180: `a, "b"` is the text `"b"`); every field is trimmed of surrounding
    /// whitespace; the first line is the header, its names non-empty and unique; every later line
    /// is a record with as many fields as the header.
    pub fn parse(path: &Path, text: &str, comments: Comments) -> Result<CsvTable, ParseError> {
        let err = |line, column, message: String| ParseError { line, column, message };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut reader = ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(Trim::All)
            .comment((comments == Comments::Hash).then_some(b'#'))
            .from_reader(text.as_bytes());
        let mut header: Option<Vec<String>> = None;
        let (mut rows, mut lines) = (Vec::new(), Vec::new());
        // The reader's own line count skips blank lines, and a record's position is where the
        // reader began to look for it (before the blank and comment lines it skipped), so a
        // record's line is counted here: from that offset past the skipped lines, then the
        // newlines before it, counted once over the text.
        let bytes = text.as_bytes();
        let skipped = |b: usize| match bytes.get(b) {
            Some(b'\n') => true,
            Some(b'\r') => bytes.get(b + 1) == Some(&b'\n'),
            Some(b'#') => comments == Comments::Hash,
            _ => false,
        };
        let mut at = (0usize, 1usize);
        let mut line_of = |byte: u64| {
            let mut byte = (byte as usize).min(text.len());
            while skipped(byte) {
                byte += bytes[byte..].iter().position(|&c| c == b'\n').map_or(bytes.len() - byte, |k| k + 1);
            }
            if byte >= at.0 {
                at = (byte, at.1 + bytes[at.0..byte].iter().filter(|&&b| b == b'\n').count());
            }
            at.1
        };
        for record in reader.records() {
            // Reading UTF-8 text from memory cannot fail; a record error is reported as it comes.
            let record = record.map_err(|e| {
                let line = e.position().map_or(1, |p| line_of(p.byte()));
                err(line, None, e.to_string())
            })?;
            let line = record.position().map_or(1, |p| line_of(p.byte()));
            if record.iter().all(str::is_empty) && record.len() <= 1 {
                continue;
            }
            match &header {
                None => {
                    let names: Vec<String> = record.iter().map(str::to_string).collect();
                    for (i, name) in names.iter().enumerate() {
                        if name.is_empty() {
                            return Err(err(line, Some(i + 1), "empty column name".into()));
                        }
                        if names[..i].contains(name) {
                            return Err(err(line, Some(i + 1), format!("column {name} twice")));
                        }
                    }
                    header = Some(names);
                }
                Some(h) => {
                    if record.len() != h.len() {
                        return Err(err(line, None, format!("{} fields, the header has {}", record.len(), h.len())));
                    }
                    rows.push(record);
                    lines.push(line);
                }
            }
        }
        let header = header.ok_or_else(|| err(1, None, "empty file".into()))?;
        Ok(CsvTable { header, rows, lines, path: path.display().to_string() })
    }
}

/// CSV text from `header` and `records`: fields quoted where RFC 4180 needs it, `\n` line ends.
pub fn write<I, R, F>(header: &[&str], records: I) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = F>,
    F: AsRef<[u8]>,
{
    let mut writer = WriterBuilder::new().flexible(true).from_writer(Vec::new());
    // Writing to memory cannot fail, and the writer's bytes are UTF-8 when its fields are.
    let _ = writer.write_record(header);
    for record in records {
        let _ = writer.write_record(record);
    }
    let bytes = writer.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, comments: Comments) -> Result<CsvTable, ParseError> {
        CsvTable::parse(Path::new("t.csv"), text, comments)
    }

    fn fields(t: &CsvTable) -> Vec<Vec<&str>> {
        t.rows.iter().map(|r| r.iter().collect()).collect()
    }

    #[test]
    fn fields_split_on_commas_with_rfc4180_quotes_and_are_trimmed() {
        let t = parse("\u{feff}a, b ,c,d\n x ,\"b,\"\"c\"\"\" ,,d \n", Comments::None).unwrap();
        assert_eq!(t.header, ["a", "b", "c", "d"]);
        assert_eq!(fields(&t), [["x", r#"b,"c""#, "", "d"]]);
        assert_eq!(t.lines, [2]);
        // A quote after a space is text, as RFC 4180 has it.
        let t = parse("a,b\n1, \"x\"\n", Comments::None).unwrap();
        assert_eq!(fields(&t), [["1", "\"x\""]]);
    }

    #[test]
    fn blank_and_comment_lines_are_skipped_and_lines_still_counted() {
        let t = parse("# a note\na,b\n\n   \n# another\n1,2\n", Comments::Hash).unwrap();
        assert_eq!((fields(&t), t.lines.clone()), (vec![vec!["1", "2"]], vec![6]));
        // Without comments, `#` is data: a one-field line is then a short record.
        let e = parse("a,b\n#x\n", Comments::None).unwrap_err();
        assert_eq!((e.line, e.column, e.message.as_str()), (2, None, "1 fields, the header has 2"));
    }

    #[test]
    fn a_short_record_a_bad_header_and_an_empty_file_name_their_line() {
        let e = parse("a,b\n\n1,2\n3\n", Comments::None).unwrap_err();
        assert_eq!((e.line, e.column), (4, None));
        let e = parse("\n\na,b,a\n", Comments::None).unwrap_err();
        assert_eq!((e.line, e.column, e.message.as_str()), (3, Some(3), "column a twice"));
        let e = parse("a,,c\n", Comments::None).unwrap_err();
        assert_eq!((e.line, e.column), (1, Some(2)));
        assert_eq!(parse("\n# only a comment\n", Comments::Hash).unwrap_err().message, "empty file");
        // A quote left open swallows the rest of the file into one field: a short record, not a
        // silent misread.
        let e = parse("a,b,c\n1,\"2\n3,4,5\n", Comments::None).unwrap_err();
        assert_eq!(e.line, 2, "{e:?}");
    }

    #[test]
    fn written_text_reads_back_field_for_field() {
        let records = [vec!["0", "positive", r#"say "x", then y"#], vec!["1", "", "line\nbreak"]];
        let text = write(&["k", "layout", "kind"], &records);
        assert_eq!(text.lines().next(), Some("k,layout,kind"));
        assert!(text.contains(r#"0,positive,"say ""x"", then y""#), "{text}");
        let t = parse(&text, Comments::None).unwrap();
        assert_eq!(fields(&t), records);
    }
}
