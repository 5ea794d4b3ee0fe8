//! Numbers in messages: every error, warning and summary that quotes a number the user gave
//! or the input held prints it through [`short`], so that no message carries float-printing
//! noise (Rust's `{}` prints `1e300` as 301 digits and `1e-320` as 320, and `0.1 + 0.2` with
//! 17 significant digits). It lives here, in the crate every other one can reach without
//! pulling in anything, so the readers, the nets, the simulator and the CLI share one rule.

/// Most significant digits a number in a message has.
pub const MESSAGE_DIGITS: usize = 6;

/// A number for a message: at most [`MESSAGE_DIGITS`] significant digits (1e300 is `1e300`,
/// not 301 digits; 0.1 + 0.2 is `0.3`), plain between 1e-4 and 1e6, in exponent form outside.
pub fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return v.to_string();
    }
    let a = v.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        // Rounding can carry into a seventh digit (999999.7 is 1000000): exponent form then.
        if significant_digits(&s) > MESSAGE_DIGITS {
            return exponent_form(v);
        }
        s
    } else {
        exponent_form(v)
    }
}

/// A time in seconds for a message: [`short`], but a time of a million seconds or more (a
/// time since 1970, about 1.7e9 s) keeps its whole seconds (`1700000010`, where [`short`]
/// would say `1.7e9` and lose which second): rounded to the second, never to float noise
/// (`1700000010.123456789` is `1700000010`).
pub fn seconds(t_s: f64) -> String {
    if t_s.is_finite() && t_s.abs() >= 1e6 && t_s.abs() < 1e20 {
        format!("{t_s:.0}")
    } else {
        short(t_s)
    }
}

/// The digits of a printed number after its leading zeros.
fn significant_digits(s: &str) -> usize {
    s.chars()
        .filter(char::is_ascii_digit)
        .skip_while(|&c| c == '0')
        .count()
}

/// `v` as `1.23457e300`: a mantissa of at most [`MESSAGE_DIGITS`] significant digits; the
/// shortest form that reads back as `v` when it is that short (`1e-320`, where rounding the
/// subnormal's digits would say `9.99989e-321`).
fn exponent_form(v: f64) -> String {
    let shortest = format!("{v:e}");
    let mantissa = shortest
        .split_once('e')
        .map_or(shortest.as_str(), |(m, _)| m);
    if significant_digits(mantissa) <= MESSAGE_DIGITS {
        return shortest;
    }
    let s = format!("{v:.5e}");
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    format!("{mantissa}e{exp}")
}

#[cfg(test)]
mod tests {
    use super::{seconds, short};

    #[test]
    fn times_keep_their_whole_seconds_and_no_noise() {
        assert_eq!(seconds(1700000010.123456), "1700000010");
        assert_eq!(seconds(12.345678901), "12.3457");
        assert_eq!(seconds(1e300), "1e300");
        assert_eq!(seconds(-0.5), "-0.5");
    }

    #[test]
    fn numbers_in_messages_have_at_most_six_significant_digits() {
        assert_eq!(short(1e300), "1e300");
        assert_eq!(short(1.7e308), "1.7e308");
        assert_eq!(short(1e-300), "1e-300");
        assert_eq!(short(1e-320), "1e-320");
        assert_eq!(short(0.4363323129985824), "0.436332");
        assert_eq!(short(0.1 + 0.2), "0.3");
        assert_eq!(short(-1.0), "-1");
        assert_eq!(short(123456.7), "123457");
        assert_eq!(short(999999.7), "1e6");
        assert_eq!(short(1700000010.123456), "1.7e9");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(2.5), "2.5");
        assert_eq!(short(1.23456789), "1.23457");
        assert_eq!(short(0.333333333), "0.333333");
        assert_eq!(short(-0.1234567), "-0.123457");
        assert_eq!(short(f64::NAN), "NaN");
    }
}
