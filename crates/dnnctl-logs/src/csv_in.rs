//! A CSV file as a table of numbers, every cell parsed, with the line of every row, so that
//! every defect has its line, column and byte offset. Records are split by the `csv` crate
//! (RFC 4180: quoted cells may hold the delimiter, doubled quotes and line ends; a UTF-8
//! BOM is skipped); the cells are parsed here, since polars' reader names no line.
//!
//! Cells: numbers (`nan` and `inf` too), `True`/`False` (1/0, as `ulog2csv` writes bools),
//! empty (missing: NaN), or vectors (`[0.33, -0.07, 2.17]`, [`vector`]): a column whose first
//! non-empty cell is a vector is a vector column, its elements the columns `p[0]`, `p[1]`,
//! ... (`R[0][2]` nested) after the header's own. Errors (the file cannot be read as a
//! table): a row with too few or too many fields, a cell that is not a number (or not a
//! vector of its column's shape), text that is not UTF-8, no header or no rows. A last line
//! without a line end (a cut file: its last number may be cut short) is kept apart
//! ([`Table::cut_line`]); what a row left out means for a flight is `dnnctl-ingest`'s.

pub mod vector;

use std::path::{Path, PathBuf};

use crate::LogError;
use vector::{element_names, is_vector, parse_vector, shape_name, split_indices};

/// One CSV file as numbers: every cell parsed, NaN where it is empty or NaN.
#[derive(Debug, Clone)]
pub struct Table {
    pub path: PathBuf,
    /// The header's columns, then the elements of its vector columns.
    pub header: Vec<String>,
    /// 1-based line of the header.
    pub header_line: u64,
    /// (1-based line, cells): one per [`Table::header`] name; a vector column's own cell NaN.
    pub rows: Vec<(u64, Vec<f64>)>,
    /// The line of a last row without a line end (not in `rows`).
    pub cut_line: Option<u64>,
    /// The vector columns.
    pub vectors: Vec<VectorColumn>,
}

/// A column of vector cells.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorColumn {
    /// Its index in the header.
    pub column: usize,
    /// Elements per nesting level.
    pub shape: Vec<usize>,
    /// The line of the cell that gave the shape.
    pub line: u64,
    /// The index in [`Table::header`] of its first element.
    pub first: usize,
}

impl Table {
    /// The index of a scalar column (a header column or a vector's element), None for a
    /// vector column itself or a name not in the table.
    pub fn column(&self, name: &str) -> Option<usize> {
        let i = self.header.iter().position(|h| h == name)?;
        (!self.vectors.iter().any(|v| v.column == i)).then_some(i)
    }

    /// Why `name` is not a scalar column although it names a vector column or an element
    /// of one (out of range, or too few or too many indices); None otherwise.
    pub fn why_not_a_column(&self, name: &str) -> Option<String> {
        if self.column(name).is_some() {
            return None;
        }
        let vector = |base: &str| self.vectors.iter().find(|v| self.header[v.column] == base);
        if let Some(v) = vector(name) {
            return Some(format!(
                "column `{name}` holds vectors of shape {} (line {}): name an element, \
                 e.g. `{}`",
                shape_name(&v.shape),
                v.line,
                self.header[v.first]
            ));
        }
        let (base, _) = split_indices(name)?;
        let v = vector(base)?;
        let last = element_names(base, &v.shape).pop().unwrap_or_default();
        Some(format!(
            "`{name}`: no such element: column `{base}` holds vectors of shape {} (line {}), \
             so its elements are `{}` to `{last}` (expected {} index(es), each below its \
             level's size)",
            shape_name(&v.shape),
            v.line,
            self.header[v.first],
            v.shape.len()
        ))
    }
}

fn csv_err(path: &Path, line: u64, column: Option<&str>, what: String) -> LogError {
    LogError::Csv {
        path: path.to_path_buf(),
        line,
        column: column.map(str::to_string),
        what,
    }
}

/// The file being parsed: where errors point.
struct Source<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    delim: u8,
}

/// A record as the `csv` crate split it: its line, its byte offset, its trimmed cells.
struct Record {
    line: u64,
    byte: u64,
    cells: Vec<String>,
}

/// Checks the whole file is UTF-8 (naming the line and byte of the first bad byte).
fn check_utf8(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    let Err(e) = std::str::from_utf8(bytes) else {
        return Ok(());
    };
    let at = e.valid_up_to();
    let line = bytes[..at].iter().filter(|b| **b == b'\n').count() as u64 + 1;
    let line_start = bytes[..at]
        .iter()
        .rposition(|b| *b == b'\n')
        .map_or(0, |i| i + 1);
    Err(csv_err(
        path,
        line,
        None,
        format!(
            "byte {} of the line (byte offset {at} of the file) is not UTF-8 text \
             (expected a UTF-8 CSV file)",
            at - line_start + 1
        ),
    ))
}

/// Every non-blank record, and whether the last one is cut (the file does not end with a
/// line end after it).
fn records(path: &Path, bytes: &[u8], delim: char) -> Result<(Vec<Record>, bool), LogError> {
    if !delim.is_ascii() {
        return Err(csv_err(
            path,
            0,
            None,
            format!("the delimiter `{delim}` is not one ASCII character (expected e.g. `,`)"),
        ));
    }
    let bom = if bytes.starts_with(b"\xef\xbb\xbf") {
        3
    } else {
        0
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .delimiter(delim as u8)
        .from_reader(&bytes[bom..]);
    let mut out = Vec::new();
    let mut last_blank = false;
    for r in reader.records() {
        let r = r.map_err(|e| {
            let (line, byte) = e
                .position()
                .map_or((0, 0), |p| (p.line(), p.byte() + bom as u64));
            csv_err(path, line, None, format!("{e} (byte offset {byte})"))
        })?;
        let pos = r.position().expect("a record read has a position");
        last_blank = r.len() == 1 && r[0].is_empty();
        if !last_blank {
            let (line, byte) = settle(bytes, pos.line(), pos.byte() + bom as u64);
            out.push(Record {
                line,
                byte,
                cells: r.iter().map(str::to_string).collect(),
            });
        }
    }
    let cut = !bytes.ends_with(b"\n") && !last_blank && !out.is_empty();
    Ok((out, cut))
}

/// The `csv` crate gives a record the position where its reading began, before the line
/// ends (and blank lines) it skips: the first byte after them, and its line.
fn settle(bytes: &[u8], mut line: u64, mut byte: u64) -> (u64, u64) {
    while let Some(b) = bytes
        .get(byte as usize)
        .filter(|b| matches!(b, b'\r' | b'\n'))
    {
        line += u64::from(*b == b'\n');
        byte += 1;
    }
    (line, byte)
}

/// One cell's number: empty is missing (NaN); True/False are bools as pyulog's ulog2csv
/// writes them.
fn number(s: &str) -> Option<f64> {
    if s.is_empty() {
        Some(f64::NAN)
    } else if s.eq_ignore_ascii_case("true") {
        Some(1.0)
    } else if s.eq_ignore_ascii_case("false") {
        Some(0.0)
    } else {
        s.parse().ok()
    }
}

/// The vector columns: those whose first non-empty cell is a vector; each gets element
/// columns after the header's own (an error when one of their names is a header column).
fn find_vectors(
    src: &Source,
    header: &mut Vec<String>,
    rows: &[Record],
    header_line: u64,
) -> Result<Vec<VectorColumn>, LogError> {
    let mut out = Vec::new();
    for c in 0..header.len() {
        let first = rows
            .iter()
            .find(|r| r.cells.get(c).is_some_and(|s| !s.is_empty()));
        let Some(r) = first.filter(|r| is_vector(&r.cells[c])) else {
            continue;
        };
        let v = parse_vector(&r.cells[c])
            .map_err(|e| cell_err(src, r, c, &header[c], &e.what, e.byte_in_cell))?;
        let names = element_names(&header[c], &v.shape);
        if let Some(n) = names.iter().find(|n| header.contains(n)) {
            return Err(csv_err(
                src.path,
                header_line,
                Some(n),
                format!(
                    "the header has a column `{n}` and column `{}` holds vectors (line {}) \
                     whose element would have that name (expected one or the other)",
                    header[c], r.line
                ),
            ));
        }
        out.push(VectorColumn {
            column: c,
            shape: v.shape,
            line: r.line,
            first: header.len(),
        });
        header.extend(names);
    }
    Ok(out)
}

/// An error about cell `c` of a record, with the byte offset of `byte_in_cell` in the file.
fn cell_err(
    src: &Source,
    r: &Record,
    c: usize,
    col: &str,
    what: &str,
    byte_in_cell: usize,
) -> LogError {
    let at = cell_start(src, r.byte, c) + byte_in_cell as u64;
    csv_err(
        src.path,
        r.line,
        Some(col),
        format!("{what} (byte offset {at} of the file)"),
    )
}

/// The byte offset of the text of cell `c` of the record starting at `start`: after the
/// `c` delimiters outside quotes, the spaces trimmed and the opening quote.
fn cell_start(src: &Source, start: u64, c: usize) -> u64 {
    let b = src.bytes;
    let (mut at, mut seen, mut quoted) = (start as usize, 0, false);
    while seen < c && at < b.len() {
        match b[at] {
            b'"' => quoted = !quoted,
            d if d == src.delim && !quoted => seen += 1,
            _ => {}
        }
        at += 1;
    }
    while at < b.len() && matches!(b[at], b' ' | b'\t') {
        at += 1;
    }
    if b.get(at) == Some(&b'"') {
        at += 1;
    }
    at as u64
}

/// One row's numbers: the header's cells, then its vector columns' elements.
fn row_values(
    src: &Source,
    r: &Record,
    header: &[String],
    vectors: &[VectorColumn],
) -> Result<Vec<f64>, LogError> {
    let mut vals = Vec::with_capacity(header.len());
    for (c, s) in r.cells.iter().enumerate() {
        let v = vectors.iter().find(|v| v.column == c);
        match (v, number(s)) {
            (None, Some(x)) => vals.push(x),
            (None, None) => {
                let what = if is_vector(s) {
                    format!("expected a number, found `{s}` (a vector in a column of numbers)")
                } else {
                    format!("expected a number, found `{s}`")
                };
                return Err(cell_err(src, r, c, &header[c], &what, 0));
            }
            (Some(_), _) => vals.push(f64::NAN),
        }
    }
    for v in vectors {
        let s = &r.cells[v.column];
        let n: usize = v.shape.iter().product();
        if s.is_empty() {
            vals.extend(std::iter::repeat_n(f64::NAN, n));
            continue;
        }
        let col = &header[v.column];
        let parsed = parse_vector(s)
            .map_err(|e| cell_err(src, r, v.column, col, &e.what, e.byte_in_cell))?;
        if parsed.shape != v.shape {
            let what = format!(
                "expected a vector of shape {} (as on line {}), found `{s}` of shape {}",
                shape_name(&v.shape),
                v.line,
                shape_name(&parsed.shape)
            );
            return Err(cell_err(src, r, v.column, col, &what, 0));
        }
        vals.extend(parsed.values);
    }
    Ok(vals)
}

/// Parses one CSV file into a [`Table`].
pub fn parse_table(path: &Path, bytes: &[u8], delim: char) -> Result<Table, LogError> {
    check_utf8(path, bytes)?;
    let (mut recs, cut) = records(path, bytes, delim)?;
    if recs.is_empty() {
        return Err(csv_err(
            path,
            1,
            None,
            "the file is empty (expected a header line)".into(),
        ));
    }
    let head = recs.remove(0);
    let header_line = head.line;
    let mut header = head.cells;
    let own = header.len();
    let cut_line = if cut {
        recs.pop().map(|r| r.line)
    } else {
        None
    };
    if recs.is_empty() && cut_line.is_none() {
        return Err(csv_err(
            path,
            header_line + 1,
            None,
            "the file has a header but no rows (expected a row after the header)".into(),
        ));
    }
    for r in &recs {
        if r.cells.len() != own {
            return Err(csv_err(
                path,
                r.line,
                None,
                format!(
                    "the row has {} fields, the header has {own} (expected one value per \
                     column; a cell holding the delimiter must be quoted; the row starts at \
                     byte offset {})",
                    r.cells.len(),
                    r.byte
                ),
            ));
        }
    }
    let src = Source {
        path,
        bytes,
        delim: delim as u8,
    };
    let vectors = find_vectors(&src, &mut header, &recs, header_line)?;
    let rows = recs
        .iter()
        .map(|r| Ok((r.line, row_values(&src, r, &header, &vectors)?)))
        .collect::<Result<Vec<_>, LogError>>()?;
    Ok(Table {
        path: path.to_path_buf(),
        header,
        header_line,
        rows,
        cut_line,
        vectors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<Table, String> {
        parse_table(Path::new("t.csv"), text.as_bytes(), ',').map_err(|e| e.to_string())
    }

    #[test]
    fn quoted_cells_bom_and_crlf_are_read_as_rfc_4180_says() {
        let t = table("\u{feff}t,\"a, b\",c\r\n0,\"1\",\"2\"\r\n1,3,\"4\"\r\n").unwrap();
        assert_eq!(t.header, ["t", "a, b", "c"]);
        assert_eq!(t.rows, [(2, vec![0.0, 1.0, 2.0]), (3, vec![1.0, 3.0, 4.0])]);
        assert_eq!(t.cut_line, None);
    }

    #[test]
    fn vector_cells_become_element_columns() {
        let text = "t,p,R\n\
                    0,\"[0.33, -0.07, 2.17]\",\"[[1. 0.]\n [0. 1.]]\"\n\
                    1,\"[1, 2, 3]\",\"[[0,1],[2,3]]\"\n";
        let t = table(text).unwrap();
        assert_eq!(t.column("p[1]"), Some(4));
        assert_eq!(t.column("R[1][0]"), Some(8));
        assert_eq!(t.column("p"), None);
        // The second row starts on line 4: the matrix cell spans lines 2 and 3.
        assert_eq!(t.rows[1].0, 4);
        assert_eq!(t.rows[0].1[3..6], [0.33, -0.07, 2.17]);
        assert_eq!(t.rows[1].1[6..], [0.0, 1.0, 2.0, 3.0]);
        assert!(t.why_not_a_column("p").unwrap().contains("name an element"));
        let e = t.why_not_a_column("p[3]").unwrap();
        assert!(e.contains("`p[0]` to `p[2]`"), "{e}");
        assert!(t.why_not_a_column("R[0]").unwrap().contains("2 index"));
        assert_eq!(t.why_not_a_column("p[2]"), None);
        assert_eq!(t.why_not_a_column("q[0]"), None);
    }

    #[test]
    fn bad_vector_cells_name_line_column_and_byte() {
        let e = table("t,p\n0,\"[1, 2, 3]\"\n1,\"[1, x, 3]\"\n").unwrap_err();
        assert!(
            e.contains("t.csv: line 3, column p: expected a number, found `x`"),
            "{e}"
        );
        assert!(e.contains("byte offset 25"), "{e}");
        let e = table("t,p\n0,\"[1, 2, 3]\"\n1,\"[1, 2]\"\n").unwrap_err();
        assert!(
            e.contains("line 3, column p: expected a vector of shape [3]"),
            "{e}"
        );
        let e = table("t,p\n0,\"[1, 2, 3]\"\n1,4\n").unwrap_err();
        assert!(e.contains("line 3, column p: expected `[`"), "{e}");
        let e = table("t,p\n0,1\n1,\"[4]\"\n").unwrap_err();
        assert!(e.contains("a vector in a column of numbers"), "{e}");
        let e = table("t,p,p[0]\n0,\"[1]\",2\n").unwrap_err();
        assert!(
            e.contains("line 1, column p[0]: the header has a column"),
            "{e}"
        );
    }

    #[test]
    fn an_unquoted_vector_is_a_field_count_error_with_a_hint() {
        let e = table("t,p\n0,[1, 2, 3]\n").unwrap_err();
        assert!(
            e.contains("line 2: the row has 4 fields, the header has 2"),
            "{e}"
        );
        assert!(
            e.contains("must be quoted; the row starts at byte offset 4)"),
            "{e}"
        );
    }

    #[test]
    fn a_cut_last_line_is_kept_apart_and_blank_lines_skipped() {
        let t = table("t,a\n\n0,1\n   \n1,2").unwrap();
        assert_eq!(t.rows, [(3, vec![0.0, 1.0])]);
        assert_eq!(t.cut_line, Some(5));
        assert!(table("").unwrap_err().contains("line 1: the file is empty"));
        assert!(table("t,a\n")
            .unwrap_err()
            .contains("line 2: the file has a header"));
    }
}
