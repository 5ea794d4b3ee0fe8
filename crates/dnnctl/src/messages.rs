//! Every error message (and `ingest`'s warnings, which may quote the input) is tidied here
//! before it is printed, so that the rules of issue 20 hold whichever crate wrote the text:
//!
//! - no number is printed with float-printing noise (Rust prints `1e300` as 301 digits and
//!   `0.1 + 0.2` as 17 significant digits): a fraction of more than 6 digits is rounded to 6
//!   significant digits (a number whose integer part has 6 or more, such as a time in
//!   seconds since 1970, keeps that part), an integer of more than 20 digits (no `u64` has
//!   more; only a float prints so) is written as `1e300`;
//! - no control character reaches the terminal: each is written as an escape (`\0`,
//!   `\x1b`), and a run of one repeated is shortened (a CSV of 5,000 NUL bytes printed
//!   them all);
//! - no quoted text (what the messages quote of the input, between `"` or backticks) is
//!   longer than 200 bytes: the rest is counted, not printed.

/// Longest quoted text printed, bytes.
pub const MAX_QUOTED_BYTES: usize = 200;
/// Longest run of one repeated control character printed before it is counted.
const MAX_RUN: usize = 8;

/// `eprintln!` of a message through [`tidy`]: every warning, note and summary line the
/// CLI prints goes through it (the errors through `main`), so a number from any crate or
/// option (`--speed 1e-320`) is printed with at most 6 significant digits.
macro_rules! say {
    ($($arg:tt)*) => {
        eprintln!("{}", $crate::messages::tidy(&format!($($arg)*)))
    };
}
pub(crate) use say;

/// `text` with the rules above applied.
pub fn tidy(text: &str) -> String {
    shorten_quotes(&escape_controls(&round_numbers(text)))
}

/// A number with at most 6 significant digits.
fn short(v: f64) -> String {
    dnnctl_io::short(v)
}

/// Whether `c` may touch a number on either side without making it part of a word, a
/// version (`0.1.0`) or a name (`run_2.5`).
fn is_boundary(c: Option<char>) -> bool {
    !matches!(c, Some(c) if c.is_alphanumeric() || c == '_' || c == '.')
}

/// Rounds the numbers with more than 6 significant digits.
fn round_numbers(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < chars.len() {
        let prev = i.checked_sub(1).map(|p| chars[p]);
        if chars[i].is_ascii_digit() && is_boundary(prev) {
            let end = number_end(&chars, i);
            let token: String = chars[i..end].iter().collect();
            if is_boundary(chars.get(end).copied()) {
                out.push_str(&rounded(&token));
                i = end;
                continue;
            }
            out.push_str(&token);
            i = end;
            continue;
        }
        out.push(chars[i]);
        i += 1;
    }
    out
}

/// The end of the number starting at `start`: digits, an optional fraction, an optional
/// exponent.
fn number_end(chars: &[char], start: usize) -> usize {
    let digits = |mut i: usize| {
        while i < chars.len() && chars[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = digits(start);
    if i + 1 < chars.len() && chars[i] == '.' && chars[i + 1].is_ascii_digit() {
        i = digits(i + 1);
    }
    if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
        let mut j = i + 1;
        if j < chars.len() && (chars[j] == '-' || chars[j] == '+') {
            j += 1;
        }
        if j < chars.len() && chars[j].is_ascii_digit() {
            i = digits(j);
        }
    }
    i
}

/// `token` as printed: itself, or shorter when its length is float-printing noise: an
/// integer of more than 20 digits, a fraction of more than 6 digits, a mantissa of more than
/// 6 significant digits. A number whose integer part alone has 6 digits or more (a time in
/// seconds since 1970) keeps that part whole: rounding it would change what it says.
fn rounded(token: &str) -> String {
    let Ok(v) = token.parse::<f64>() else {
        return token.to_string();
    };
    let significant = |s: &str| {
        s.chars()
            .filter(char::is_ascii_digit)
            .skip_while(|&c| c == '0')
            .count()
    };
    if let Some((mantissa, _)) = token.split_once(['e', 'E']) {
        return if significant(mantissa) > 6 {
            short(v)
        } else {
            token.to_string()
        };
    }
    match token.split_once('.') {
        None if token.len() > 20 => short(v),
        None => token.to_string(),
        Some((_, fraction)) if fraction.len() <= 6 => token.to_string(),
        Some((int, _)) if significant(int) >= 6 => format!("{v:.0}"),
        Some(_) => short(v),
    }
}

/// Control characters as escapes, long runs of one counted.
fn escape_controls(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if !c.is_control() || c == '\n' || c == '\t' {
            out.push(c);
            i += 1;
            continue;
        }
        let run = chars[i..].iter().take_while(|&&d| d == c).count();
        let escaped = match c {
            '\0' => "\\0".to_string(),
            '\r' => "\\r".to_string(),
            c => format!("\\x{:02x}", c as u32),
        };
        for _ in 0..run.min(MAX_RUN) {
            out.push_str(&escaped);
        }
        if run > MAX_RUN {
            out.push_str(&format!("...({} more)", run - MAX_RUN));
        }
        i += run;
    }
    out
}

/// Quoted texts (between two `"` or two backticks) longer than [`MAX_QUOTED_BYTES`] cut, the
/// rest counted.
fn shorten_quotes(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(4096));
    let mut rest = text;
    while let Some(open) = rest.find(['"', '`']) {
        let quote = &rest[open..=open];
        out.push_str(&rest[..=open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find(quote) else {
            rest = after;
            break;
        };
        let quoted = &after[..close];
        if quoted.len() > MAX_QUOTED_BYTES {
            let mut cut = MAX_QUOTED_BYTES;
            while !quoted.is_char_boundary(cut) {
                cut -= 1;
            }
            out.push_str(&quoted[..cut]);
            out.push_str(&format!("...({} bytes more)", quoted.len() - cut));
        } else {
            out.push_str(quoted);
        }
        out.push_str(quote);
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::tidy;

    #[test]
    fn long_numbers_are_rounded_and_others_kept() {
        let huge = format!("--duration {}: must be", 1e300);
        assert_eq!(tidy(&huge), "--duration 1e300: must be");
        assert_eq!(tidy("limit 0.4363323129985824 rad"), "limit 0.436332 rad");
        assert_eq!(
            tidy("byte offset 1234567 at t 1700000000123456789 ns"),
            "byte offset 1234567 at t 1700000000123456789 ns"
        );
        assert_eq!(
            tidy("version 0.1.0, run_2.123456789"),
            "version 0.1.0, run_2.123456789"
        );
        assert_eq!(
            tidy("x 2.5e-7 and 1.234567891e-300"),
            "x 2.5e-7 and 1.23457e-300"
        );
        assert_eq!(tidy("sha abc123456789012"), "sha abc123456789012");
        assert_eq!(
            tidy("from 1700000010 s to 1700000010.5 s, then 1700000010.12345678"),
            "from 1700000010 s to 1700000010.5 s, then 1700000010"
        );
    }

    #[test]
    fn control_characters_are_escaped_and_long_quotes_cut() {
        let nul = format!("column \"{}\" unknown", "\0".repeat(5000));
        let t = tidy(&nul);
        assert!(t.len() < 300, "{t}");
        assert!(t.contains("\\0\\0") && t.contains("4992 more"), "{t}");
        let long = format!("column \"{}\" unknown", "a".repeat(1000));
        let t = tidy(&long);
        assert!(t.contains("(800 bytes more)"), "{t}");
        assert!(t.len() < 260, "{t}");
        assert_eq!(tidy("a \"short\" one\n  next"), "a \"short\" one\n  next");
        let cell = format!("found `{}`", "b".repeat(5000));
        assert!(
            tidy(&cell).ends_with("...(4800 bytes more)`"),
            "{}",
            tidy(&cell)
        );
    }
}
