//! Timestamp glitches in a ULog topic: a sample whose `timestamp` is behind the latest kept
//! one on its topic, or that jumps ahead of its next sample when that one carries on from the
//! samples before (one flipped byte in a timestamp does either). Such a sample is left out
//! before the roles are read, counted per topic in the gaps and named in a warning, and ends
//! the segment at the latest kept time (the row rule, [`crate::rows`]), as a message whose
//! time goes back is in MCAP, bags and CSV. A time outlier (far ahead of both neighbours) and
//! a duplicate (the time of the sample before) are counted and worded as in every format
//! with topics ([`rows::OddTimes`]): the outlier left out, the first of the duplicates kept.
//! `--strict` makes the first an error.

use super::*;

/// How one sample's timestamp stands, against the samples around it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Verdict {
    Kept,
    /// Far ahead of both neighbours ([`rows::time_outliers`]).
    Outlier,
    /// The time of the latest kept sample again.
    Duplicate,
    /// Behind the latest kept, or a jump ahead (less than a gap) the next sample comes back
    /// from ([`glitches`]).
    Glitch,
}

/// Each sample's [`Verdict`], the outliers judged first (as in every format's row rule).
fn verdicts(t_s: &[f64], gap_periods: f64) -> Vec<Verdict> {
    let outliers = rows::time_outliers(t_s, gap_periods);
    let glitched = glitches(t_s);
    let mut latest: Option<f64> = None;
    let mut g = glitched.iter().peekable();
    let mut out = Vec::with_capacity(t_s.len());
    for (i, &t) in t_s.iter().enumerate() {
        let glitch = g.next_if_eq(&&i).is_some();
        out.push(if outliers[i] {
            Verdict::Outlier
        } else if glitch {
            Verdict::Glitch
        } else if latest == Some(t) {
            Verdict::Duplicate
        } else {
            latest = Some(t);
            Verdict::Kept
        });
    }
    out
}

/// The samples of each topic of `log` left out for their timestamp: time outliers and
/// duplicates counted as every format counts them ([`rows::OddTimes`]), other glitches
/// counted per topic; each a warning, each outlier or glitch a segment break (a duplicate
/// leaves the steps the log would have without it). `--strict` makes the first an error.
pub(super) fn drop_time_glitches(
    log: &mut Ulog,
    bytes: &[u8],
    path: &Path,
    (strict, gap_periods): (bool, f64),
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    for topic in &mut log.topics {
        let Some(f) = topic.field("timestamp").cloned() else {
            continue;
        };
        let t_s: Vec<f64> = topic
            .samples
            .iter()
            .map(|&(a, _)| f.scalar.read(&bytes[a + f.offset..]) * 1e-6)
            .collect();
        let verdicts = verdicts(&t_s, gap_periods);
        if strict {
            strict_error(topic, &t_s, &verdicts, path)?;
        }
        let label = topic.label();
        let sample = |i: usize| {
            let (start, end) = topic.samples[i];
            &bytes[start..end]
        };
        let mut odd = rows::OddTimes::default();
        let mut glitched: Vec<usize> = Vec::new();
        let mut kept = Vec::with_capacity(topic.samples.len());
        let mut kept_t: Vec<f64> = Vec::with_capacity(kept.capacity());
        let mut latest_kept: Option<usize> = None;
        for (i, v) in verdicts.iter().enumerate() {
            match v {
                Verdict::Kept => {
                    kept.push(topic.samples[i]);
                    kept_t.push(t_s[i]);
                    latest_kept = Some(i);
                    continue;
                }
                Verdict::Duplicate => {
                    let before = latest_kept.map(sample);
                    odd.duplicate(i, t_s[i], before != Some(sample(i)));
                    continue;
                }
                Verdict::Outlier => odd.outlier(i, t_s[i]),
                Verdict::Glitch => glitched.push(i),
            }
            rows::leave_out(&kept_t, &mut series.breaks_s);
        }
        let names = rows::SeriesNames {
            topic: &label,
            child_note: "",
            time_source: "timestamp",
        };
        odd.report(&names, |m| format!("message {m}"), t_s.len(), series)
            .map_err(|(m, time, count)| outlier_error(topic, path, m, time, count, t_s.len()))?;
        topic.samples = kept;
        report_glitches(&label, &glitched, &t_s, series);
    }
    Ok(())
}

/// The error for the time outlier at sample `m` of `topic` (`count` of them among `rows`).
fn outlier_error(
    topic: &Topic,
    path: &Path,
    m: usize,
    time: f64,
    count: u64,
    rows: usize,
) -> IngestError {
    let place = format!("topic {}, message {m}, field timestamp", topic.label());
    rows::outlier_error(path, place, time, count, rows)
}

/// `--strict`: the first sample of `topic` that is not kept, as its error.
fn strict_error(
    topic: &Topic,
    t_s: &[f64],
    verdicts: &[Verdict],
    path: &Path,
) -> Result<(), IngestError> {
    let Some(first) = verdicts.iter().position(|v| *v != Verdict::Kept) else {
        return Ok(());
    };
    let place = |at: usize| format!("topic {}, message {at}, field timestamp", topic.label());
    Err(match verdicts[first] {
        Verdict::Outlier => outlier_error(topic, path, first, t_s[first], 1, t_s.len()),
        Verdict::Duplicate => IngestError::DuplicateTime {
            path: path.to_path_buf(),
            place: place(first),
            time_s: t_s[first],
        },
        _ => {
            // A jump ahead is told by the sample after it, which goes back.
            let (at, found) = if first + 1 < t_s.len() && t_s[first + 1] < t_s[first] {
                (first + 1, t_s[first + 1])
            } else {
                (first, t_s[first])
            };
            let glitched: Vec<usize> = (0..verdicts.len())
                .filter(|&i| verdicts[i] == Verdict::Glitch)
                .collect();
            let previous_s = if at == first {
                kept_before(t_s, &glitched, first)
            } else {
                t_s[first]
            };
            IngestError::TimeBackwards {
                path: path.to_path_buf(),
                place: place(at),
                previous_s,
                found_s: found,
            }
        }
    })
}

/// The samples of topic `label` left out for a timestamp glitch (`glitched`, indices into
/// `t_s`): counted in `series.gaps`, with a warning naming the first.
fn report_glitches(label: &str, glitched: &[usize], t_s: &[f64], series: &mut LogSeries) {
    let Some(&first) = glitched.first() else {
        return;
    };
    *series
        .gaps
        .entry(format!(
            "timestamp glitches in {label} (a time behind the latest kept, or a jump the \
             next sample comes back from; the samples are left out)"
        ))
        .or_insert(0) += glitched.len() as u64;
    series.warnings.push(format!(
        "topic {label}: {} samples with a glitched timestamp were left out and split \
         segments; the first: message {first}, timestamp {} s",
        glitched.len(),
        dnnctl_io::seconds(t_s[first])
    ));
}

/// The latest time kept before sample `i`.
fn kept_before(t_s: &[f64], glitches: &[usize], i: usize) -> f64 {
    (0..i)
        .rev()
        .find(|k| glitches.binary_search(k).is_err())
        .map_or(f64::NEG_INFINITY, |k| t_s[k])
}

/// The indices (ascending) of the samples whose time is behind the latest kept one, or
/// ahead of the next sample when that one is not behind the latest kept.
fn glitches(t_s: &[f64]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut latest: Option<f64> = None;
    for (i, &t) in t_s.iter().enumerate() {
        let behind = latest.is_some_and(|l| t < l);
        let spike = t_s
            .get(i + 1)
            .is_some_and(|&next| next < t && latest.is_none_or(|l| next >= l));
        if behind || spike {
            out.push(i);
        } else {
            latest = Some(t);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::glitches;

    #[test]
    fn a_time_behind_or_a_jump_the_next_sample_comes_back_from_is_a_glitch() {
        let t = [0.0, 0.1, 0.2, 0.3, 0.4];
        assert!(glitches(&t).is_empty());
        // A jump ahead, a time behind, both, and a time behind at the end.
        assert_eq!(glitches(&[0.0, 0.1, 9e9, 0.3, 0.4]), [2]);
        assert_eq!(glitches(&[0.0, 0.1, -5.0, 0.3, 0.4]), [2]);
        assert_eq!(glitches(&[0.0, 0.1, 7e6, 0.3, 0.4, 0.5, -1.0, 0.7]), [2, 6]);
        assert_eq!(glitches(&[0.0, 0.1, 0.2, 0.0]), [3]);
        // A repeated time is not a glitch (the row rule's word on repeats is the format's).
        assert!(glitches(&[0.0, 0.1, 0.1, 0.2]).is_empty());
        // A jump ahead at the first sample.
        assert_eq!(glitches(&[5e9, 0.1, 0.2]), [0]);
    }
}
