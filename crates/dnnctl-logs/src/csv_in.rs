//! A CSV file as a table of numbers, every cell parsed, with the line of every row, so that
//! every defect has its line and column. Written by hand rather than through polars' reader
//! for that reason.
//!
//! Cells: numbers (`nan` and `inf` too), `True`/`False` (1/0, as `ulog2csv` writes bools),
//! or empty (missing: NaN). Errors (the file cannot be read as a table): a row with too few or
//! too many fields, a cell that is not a number, text that is not UTF-8, no header or no rows.
//! A last line without a line end (a cut file: its last number may be cut short) is kept
//! apart ([`Table::cut_line`]); what a row left out means for a flight is `dnnctl-ingest`'s.

use std::path::{Path, PathBuf};

use crate::LogError;

fn split_line(line: &str, delim: char) -> Vec<&str> {
    line.split(delim)
        .map(|c| {
            let c = c.trim();
            c.strip_prefix('"')
                .and_then(|c| c.strip_suffix('"'))
                .unwrap_or(c)
        })
        .collect()
}

/// One CSV file as numbers: every cell parsed, NaN where it is empty or NaN.
#[derive(Debug, Clone)]
pub struct Table {
    pub path: PathBuf,
    pub header: Vec<String>,
    /// 1-based line of the header.
    pub header_line: u64,
    /// (1-based line, cells).
    pub rows: Vec<(u64, Vec<f64>)>,
    /// The line of a last row without a line end (not in `rows`).
    pub cut_line: Option<u64>,
}

impl Table {
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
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

/// Parses one CSV file into a [`Table`].
pub fn parse_table(path: &Path, bytes: &[u8], delim: char) -> Result<Table, LogError> {
    let err = |line, column: Option<&str>, what| csv_err(path, line, column, what);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let line = bytes[..at].iter().filter(|b| **b == b'\n').count() as u64 + 1;
        let line_start = bytes[..at]
            .iter()
            .rposition(|b| *b == b'\n')
            .map_or(0, |i| i + 1);
        err(
            line,
            None,
            format!(
                "byte {} of the line (byte offset {at} of the file) is not UTF-8 text \
                 (expected a UTF-8 CSV file)",
                at - line_start + 1
            ),
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let (header_line, header) = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((i, l)) => break (i as u64 + 1, split_line(l, delim)),
            None => {
                return Err(err(
                    1,
                    None,
                    "the file is empty (expected a header line)".into(),
                ))
            }
        }
    };
    let header: Vec<String> = header.into_iter().map(str::to_string).collect();
    let cut = (!text.ends_with('\n')).then(|| text.lines().count().saturating_sub(1));
    let mut rows = Vec::new();
    let mut cut_line = None;
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let lno = i as u64 + 1;
        if cut == Some(i) {
            cut_line = Some(lno);
            break;
        }
        let cells = split_line(line, delim);
        if cells.len() != header.len() {
            return Err(err(
                lno,
                None,
                format!(
                    "the row has {} fields, the header has {} (expected one value per column)",
                    cells.len(),
                    header.len()
                ),
            ));
        }
        let mut vals = Vec::with_capacity(cells.len());
        for (c, s) in cells.iter().enumerate() {
            // Empty is a missing value; True/False are bools as pyulog's ulog2csv writes them.
            let v = if s.is_empty() {
                f64::NAN
            } else if s.eq_ignore_ascii_case("true") {
                1.0
            } else if s.eq_ignore_ascii_case("false") {
                0.0
            } else {
                s.parse::<f64>().map_err(|_| {
                    err(
                        lno,
                        Some(&header[c]),
                        format!("expected a number, found `{s}`"),
                    )
                })?
            };
            vals.push(v);
        }
        rows.push((lno, vals));
    }
    if rows.is_empty() && cut_line.is_none() {
        return Err(err(
            header_line + 1,
            None,
            "the file has a header but no rows (expected a row after the header)".into(),
        ));
    }
    Ok(Table {
        path: path.to_path_buf(),
        header,
        header_line,
        rows,
        cut_line,
    })
}
