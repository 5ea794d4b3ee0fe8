//! Reading a CSV flight: `dnnctl fly`'s columns by default, or any export through a column
//! mapping. Every row is a control step (its command and the pose and reference at that
//! time). Written by hand rather than through polars' reader, so that a short or long row, a
//! cell that is not a number or a NaN, and a time that repeats or goes back are errors with
//! their line and column. A last line without a line end is a cut file: that row is not used
//! and counted lost (an error under `strict`), since its last number may be cut short.

use std::path::Path;

use crate::mapping::CsvMapping;
use crate::series::{rate_and_span, yaw_of, CommandSeries, LogSeries, PoseSeries, RoleSource};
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

/// The loss reason of a last line without a line end.
pub const CUT_LAST_LINE: &str = "a last line without a line end (the file is cut)";

/// Reads a CSV log from `bytes`. `strict`: a cut last line is an error.
pub fn read_csv_log(
    name: &str,
    path: &Path,
    bytes: &[u8],
    map: &CsvMapping,
    strict: bool,
) -> Result<LogSeries, LogError> {
    let err = |line: u64, column: Option<&str>, what: String| LogError::Csv {
        path: path.to_path_buf(),
        line,
        column: column.map(str::to_string),
        what,
    };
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
    let delim = map.delimiter.unwrap_or(',');
    let mut lines = text.lines().enumerate();
    let header = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((i, l)) => break (i, split_line(l, delim)),
            None => {
                return Err(err(
                    1,
                    None,
                    "the file is empty (expected a header line)".into(),
                ))
            }
        }
    };
    let (header_line, header) = header;
    let col = |name: &str| -> Result<usize, LogError> {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            err(
                header_line as u64 + 1,
                Some(name),
                format!(
                    "no such column in the header (expected by the {}; the header has: {})",
                    if *map == CsvMapping::fly() {
                        "default dnnctl fly columns"
                    } else {
                        "column mapping"
                    },
                    header.join(", ")
                ),
            )
        })
    };
    let cols3 = |v: &[String]| -> Result<[usize; 3], LogError> {
        Ok([col(&v[0])?, col(&v[1])?, col(&v[2])?])
    };
    let t_col = col(&map.time)?;
    let scale = map.time_scale().map_err(|e| err(0, None, e))?;
    let pos = cols3(&map.position)?;
    let vel = map.velocity.as_deref().map(cols3).transpose()?;
    let rpos = cols3(&map.reference_position)?;
    let rvel = map.reference_velocity.as_deref().map(cols3).transpose()?;
    let cmd = cols3(&map.command)?;
    let quat = match &map.quaternion {
        Some(q) => Some([col(&q[0])?, col(&q[1])?, col(&q[2])?, col(&q[3])?]),
        None => None,
    };
    let yaw_col = map.yaw.as_deref().map(col).transpose()?;

    let mut pose = PoseSeries {
        yaw_rad: (quat.is_some() || yaw_col.is_some()).then(Vec::new),
        orientation_xyzw: quat.map(|_| Vec::new()),
        velocity_world_m_s: vel.map(|_| Vec::new()),
        ..Default::default()
    };
    let mut reference = PoseSeries {
        velocity_world_m_s: rvel.map(|_| Vec::new()),
        ..Default::default()
    };
    let mut command = CommandSeries::default();
    let mut warnings = Vec::new();
    let mut lost = std::collections::BTreeMap::new();
    // The last line, when the file does not end with a line end.
    let cut = (!text.ends_with('\n')).then(|| text.lines().count().saturating_sub(1));
    let mut last_line = header_line as u64 + 1;
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let lno = i as u64 + 1;
        if cut == Some(i) {
            let what = format!(
                "the last line has no line end: the file is cut, so the row may be too \
                 (expected every line to end with a line end){}",
                if strict { "" } else { "; the row is not used" }
            );
            if strict {
                return Err(err(lno, None, what));
            }
            warnings.push(format!("{}: line {lno}: {what}", path.display()));
            lost.insert(CUT_LAST_LINE.to_string(), 1);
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
        let num = |c: usize| -> Result<f64, LogError> {
            let s = cells[c];
            let v: f64 = s.parse().map_err(|_| {
                err(
                    lno,
                    Some(header[c]),
                    format!("expected a number, found `{s}`"),
                )
            })?;
            if !v.is_finite() {
                return Err(LogError::NonFinite {
                    path: path.to_path_buf(),
                    place: format!("line {lno}, column {}", header[c]),
                });
            }
            Ok(v)
        };
        let n3 = |c: [usize; 3]| -> Result<[f64; 3], LogError> {
            Ok([num(c[0])?, num(c[1])?, num(c[2])?])
        };
        let t = num(t_col)? * scale;
        if let Some(&prev) = command.t_s.last() {
            if t == prev {
                return Err(err(
                    lno,
                    Some(map.time.as_str()),
                    format!(
                        "the time {t} s repeats that of line {last_line} (expected increasing \
                         times: one row per control step)"
                    ),
                ));
            }
            if t < prev {
                return Err(LogError::TimeBackwards {
                    path: path.to_path_buf(),
                    place: format!("line {lno}, column {}", map.time),
                    previous_s: prev,
                    found_s: t,
                });
            }
        }
        last_line = lno;
        pose.t_s.push(t);
        reference.t_s.push(t);
        command.t_s.push(t);
        pose.position_m.push(n3(pos)?);
        reference.position_m.push(n3(rpos)?);
        command.u.push(n3(cmd)?);
        if let (Some(c), Some(v)) = (vel, pose.velocity_world_m_s.as_mut()) {
            v.push(n3(c)?);
        }
        if let (Some(c), Some(v)) = (rvel, reference.velocity_world_m_s.as_mut()) {
            v.push(n3(c)?);
        }
        if let (Some(q), Some(o)) = (quat, pose.orientation_xyzw.as_mut()) {
            o.push([num(q[0])?, num(q[1])?, num(q[2])?, num(q[3])?]);
        }
        if let Some(y) = pose.yaw_rad.as_mut() {
            y.push(match (quat, yaw_col) {
                (Some(q), _) => yaw_of(&[num(q[0])?, num(q[1])?, num(q[2])?, num(q[3])?]),
                (None, Some(c)) => num(c)?,
                _ => 0.0,
            });
        }
    }
    if command.t_s.is_empty() {
        return Err(err(
            header_line as u64 + 2,
            None,
            "the file has a header but no rows (expected a row after the header)".into(),
        ));
    }
    let (rate, span) = rate_and_span(&command.t_s);
    let role = |cols: Vec<&String>, has_velocity: bool| RoleSource {
        source: cols
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(","),
        schema: "csv".into(),
        fields: cols.iter().map(|s| s.to_string()).collect(),
        chosen_by: if *map == CsvMapping::fly() {
            "default (dnnctl fly's columns)".into()
        } else {
            "mapping".into()
        },
        messages: command.t_s.len() as u64,
        rate_hz: rate,
        span_s: span,
        has_velocity,
    };
    let mut pcols: Vec<&String> = map.position.iter().collect();
    if let Some(v) = &map.velocity {
        pcols.extend(v.iter());
    }
    if let Some(q) = &map.quaternion {
        pcols.extend(q.iter());
    }
    if let Some(y) = &map.yaw {
        pcols.push(y);
    }
    let mut rcols: Vec<&String> = map.reference_position.iter().collect();
    if let Some(v) = &map.reference_velocity {
        rcols.extend(v.iter());
    }
    let roles = [
        role(pcols, vel.is_some()),
        role(rcols, rvel.is_some()),
        role(map.command.iter().collect(), false),
    ];
    Ok(LogSeries {
        name: name.to_string(),
        pose,
        reference,
        command,
        roles,
        time_source: format!("column {} ({})", map.time, map.time_unit),
        warnings,
        lost,
    })
}
