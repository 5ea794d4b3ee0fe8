//! Timestamp glitches in a ULog topic: a sample whose `timestamp` is behind the latest kept
//! one on its topic, or that jumps ahead of its next sample when that one carries on from the
//! samples before (one flipped byte in a timestamp does either). Such a sample is left out
//! before the roles are read, counted per topic in the gaps and named in a warning, and ends
//! the segment at the latest kept time (the row rule, [`crate::rows`]), as a message whose
//! time goes back is in MCAP, bags and CSV; `--strict` makes the first an error.

use super::*;

/// The samples of each topic of `log` with a timestamp glitch removed, counted in
/// `series.gaps`, with a warning per topic and a segment break each.
pub(super) fn drop_time_glitches(
    log: &mut Ulog,
    bytes: &[u8],
    path: &Path,
    strict: bool,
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
        let glitches = glitches(&t_s);
        let Some(&first) = glitches.first() else {
            continue;
        };
        if strict {
            // A jump ahead is told by the sample after it, which goes back.
            let (at, found) = if first + 1 < t_s.len() && t_s[first + 1] < t_s[first] {
                (first + 1, t_s[first + 1])
            } else {
                (first, t_s[first])
            };
            let previous_s = if at == first {
                kept_before(&t_s, &glitches, first)
            } else {
                t_s[first]
            };
            return Err(IngestError::TimeBackwards {
                path: path.to_path_buf(),
                place: format!("topic {}, message {at}, field timestamp", topic.label()),
                previous_s,
                found_s: found,
            });
        }
        let label = topic.label();
        let mut kept = Vec::with_capacity(topic.samples.len() - glitches.len());
        let mut kept_t: Vec<f64> = Vec::with_capacity(kept.capacity());
        let mut g = glitches.iter().peekable();
        for (i, &s) in topic.samples.iter().enumerate() {
            if g.peek() == Some(&&i) {
                g.next();
                rows::leave_out(&kept_t, &mut series.breaks_s);
                continue;
            }
            kept.push(s);
            kept_t.push(t_s[i]);
        }
        topic.samples = kept;
        *series
            .gaps
            .entry(format!(
                "timestamp glitches in {label} (a time behind the latest kept, or a jump the \
                 next sample comes back from; the samples are left out)"
            ))
            .or_insert(0) += glitches.len() as u64;
        series.warnings.push(format!(
            "topic {label}: {} samples with a glitched timestamp were left out and split \
             segments; the first: message {first}, timestamp {} s",
            glitches.len(),
            t_s[first]
        ));
    }
    Ok(())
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
