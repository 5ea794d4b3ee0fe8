//! Value parsers for the integer options whose range is the command line's own (counts of
//! repetitions, jobs, samples): clap refuses a value outside it before anything runs, with
//! a message naming the option, the value and the range. Options that configure a library
//! (the simulator, training, the learner) are checked by that library's `validate`.

/// A count in `LO..=HI`, for `#[arg(value_parser = count::<u32, LO, HI>)]` (`HI` must fit
/// `T`).
pub fn count<T: TryFrom<u64>, const LO: u64, const HI: u64>(s: &str) -> Result<T, String> {
    let n: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number; it must be {LO} to {HI}"))?;
    if (LO..=HI).contains(&n) {
        T::try_from(n).map_err(|_| format!("{n} is too large; it must be {LO} to {HI}"))
    } else {
        Err(format!("{n} is out of range; it must be {LO} to {HI}"))
    }
}

#[cfg(test)]
mod tests {
    use super::count;

    #[test]
    fn counts_in_range_only() {
        assert_eq!(count::<u32, 1, 10>("1"), Ok(1));
        assert_eq!(count::<u32, 1, 10>("10"), Ok(10));
        assert!(count::<u32, 1, 10>("0").unwrap_err().contains("1 to 10"));
        assert!(count::<u32, 1, 10>("11")
            .unwrap_err()
            .contains("out of range"));
        assert!(count::<u32, 1, 10>("-1")
            .unwrap_err()
            .contains("not a whole number"));
        assert!(count::<usize, 0, 3>("1e9").is_err());
    }
}
