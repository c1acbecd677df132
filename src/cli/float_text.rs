//! Floats as text, exactly as Rust's `Display` writes them (`{}`: the shortest digits that
//! read back to the same float, never an exponent: `1e-7` is `0.0000001`, `1e20` is
//! `100000000000000000000`, `1.0` is `1`, `-0.0` is `-0`; `NaN`, `inf`, `-inf`), in about a
//! third of the time. For the CSV of `bag export`, where floats are most of the text.
//!
//! The digits come from `zmij`, the shortest that read back, laid out here without its
//! exponent. The one way they can differ from `Display`'s: when the float lies exactly
//! halfway between the two closest shortest candidates (`-1298351.25f32` between `.2` and
//! `.3`), zmij takes the even last digit and `Display` the larger magnitude; such a float
//! has a short exact decimal expansion, which is checked for and the digit raised.

/// A float `zmij` formats: `f32` or `f64`.
pub trait Float: zmij::Float + Copy {
    /// Whether it is NaN or infinite.
    fn is_special(self) -> bool;
    /// Its `Display` text, for NaN and the infinities.
    fn special(self) -> &'static str;
    /// Whether it is zero (of either sign).
    fn is_zero(self) -> bool;
    /// Whether its sign bit is set.
    fn negative(self) -> bool;
    /// Its absolute value.
    fn abs(self) -> Self;
    /// `(m, e)` with the float's magnitude `m × 2^e` exactly.
    fn parts(self) -> (u64, i32);
}

macro_rules! float {
    ($t:ty, $bits:expr) => {
        impl Float for $t {
            fn is_special(self) -> bool {
                !self.is_finite()
            }
            fn special(self) -> &'static str {
                if self.is_nan() {
                    "NaN"
                } else if self > 0.0 {
                    "inf"
                } else {
                    "-inf"
                }
            }
            fn is_zero(self) -> bool {
                self == 0.0
            }
            fn negative(self) -> bool {
                self.is_sign_negative()
            }
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            fn parts(self) -> (u64, i32) {
                const FRAC: u32 = <$t>::MANTISSA_DIGITS - 1;
                let bits = u64::from(self.to_bits());
                let frac = bits & ((1 << FRAC) - 1);
                let biased = ((bits >> FRAC) & ((1 << ($bits - 1 - FRAC)) - 1)) as i32;
                let bias = <$t>::MAX_EXP - 1 + FRAC as i32;
                if biased == 0 {
                    (frac, 1 - bias)
                } else {
                    (frac | (1 << FRAC), biased - bias)
                }
            }
        }
    };
}

float!(f32, 32);
float!(f64, 64);

/// Appends `x` as `format!("{x}")` would write it.
pub fn push<F: Float>(out: &mut Vec<u8>, x: F) {
    if x.is_special() {
        out.extend_from_slice(x.special().as_bytes());
        return;
    }
    if x.negative() {
        out.push(b'-');
    }
    if x.is_zero() {
        out.push(b'0');
        return;
    }
    let mut buf = zmij::Buffer::new();
    let text = buf.format_finite(x.abs()).as_bytes();
    // zmij writes `123.45`, `0.00012` and `1200.0` for the usual magnitudes, `1.2345e+30`
    // and `1e-07` beyond them.
    // The exponent, if any, is in the last five bytes (`e+308`).
    let tail = text.len().saturating_sub(5);
    let (mantissa, exp) = match text[tail..].iter().position(|&c| c == b'e') {
        None => (text, None),
        Some(i) => (&text[..tail + i], Some(parse_exp(&text[tail + i + 1..]))),
    };
    if let Some(exact) = short_expansion(x) {
        let mut raised = [0u8; 48];
        if let Some(m) = raise_tie(mantissa, exact, &mut raised) {
            return push_digits(out, m, exp.unwrap_or(0));
        }
    }
    match exp {
        None => out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text)),
        Some(e) => push_digits(out, mantissa, e),
    }
}

/// The significant digits of `x`'s exact decimal expansion, as an integer, when it has a
/// fraction and at most 19 of them (only such a float can lie halfway between two shortest
/// candidates: its expansion is those digits and a final 5).
fn short_expansion<F: Float>(x: F) -> Option<u64> {
    let (mut m, mut e) = x.parts();
    if m == 0 {
        return None;
    }
    let zeros = m.trailing_zeros();
    m >>= zeros;
    e += zeros as i32;
    // m / 2^k = m × 5^k / 10^k: the digits are m × 5^k.
    let k = u32::try_from(-e).ok().filter(|&k| k > 0 && k <= 27)?;
    m.checked_mul(5u64.checked_pow(k)?)
        .filter(|&n| n < 10_000_000_000_000_000_000)
}

/// When `exact` (the digits of the float's exact expansion) is zmij's digits in `mantissa`
/// followed by a 5, the float lies halfway and zmij took the lower candidate: `mantissa`
/// with its last digit raised (written to `buf`), as `Display` has it.
fn raise_tie<'b>(mantissa: &[u8], exact: u64, buf: &'b mut [u8; 48]) -> Option<&'b [u8]> {
    let mut itoa = itoa::Buffer::new();
    let (last, head) = itoa.format(exact).as_bytes().split_last()?;
    // zmij's significant digits (its leading zeros and point left out).
    let mut digits = mantissa
        .iter()
        .filter(|c| c.is_ascii_digit())
        .skip_while(|&&c| c == b'0');
    let same = head.iter().all(|h| digits.next() == Some(h)) && digits.next().is_none();
    if *last != b'5' || !same {
        return None;
    }
    let out = buf.get_mut(..mantissa.len())?;
    out.copy_from_slice(mantissa);
    let at = out.iter().rposition(u8::is_ascii_digit)?;
    // zmij's digit in a tie is even: raising it carries nothing.
    if out[at] == b'9' {
        return None;
    }
    out[at] += 1;
    Some(out)
}

/// Appends, without an exponent, the number `mantissa` × 10^`exp` (`mantissa` holding
/// digits and at most one point).
fn push_digits(out: &mut Vec<u8>, mantissa: &[u8], exp: i32) {
    let mut digits = [0u8; 40];
    let mut n = 0;
    // Digits before the point, counted after any leading zeros.
    let mut before = 0i32;
    let mut point = false;
    for &c in mantissa {
        if c == b'.' {
            point = true;
        } else if n == 0 && c == b'0' {
            if point {
                before -= 1;
            }
        } else {
            // At most 17 significant digits: what does not fit is zeros.
            if n < digits.len() {
                digits[n] = c;
                n += 1;
            }
            if !point {
                before += 1;
            }
        }
    }
    while n > 1 && digits[n - 1] == b'0' {
        n -= 1;
    }
    let digits = &digits[..n];
    // The value is 0.d₁d₂… × 10^e.
    let e = before + exp;
    let len = n as i32;
    if e <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-e) as usize, b'0');
        out.extend_from_slice(digits);
    } else if e < len {
        out.extend_from_slice(&digits[..e as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[e as usize..]);
    } else {
        out.extend_from_slice(digits);
        out.resize(out.len() + (e - len) as usize, b'0');
    }
}

/// The exponent after zmij's `e` (`+30`, `-07`).
fn parse_exp(s: &[u8]) -> i32 {
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, s),
    };
    let v = s
        .iter()
        .fold(0i32, |acc, &c| acc * 10 + i32::from(c.wrapping_sub(b'0')));
    if neg {
        -v
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text<F: Float>(x: F) -> String {
        let mut out = Vec::new();
        push(&mut out, x);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn writes_what_display_writes() {
        let f64s = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.3,
            1.5,
            1e-7,
            2.5e-7,
            1e20,
            1e21,
            1e22,
            123456789.0,
            1e15,
            1e16,
            1e17,
            0.000123,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            f64::EPSILON,
            std::f64::consts::PI,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            9007199254740993.0,
            std::f64::consts::FRAC_1_SQRT_2,
        ];
        for x in f64s {
            assert_eq!(text(x), format!("{x}"), "{x:e}");
        }
        let f32s = [
            0.0f32,
            -0.0,
            0.1,
            -3.5,
            1e-40,
            65504.0,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
            f32::NAN,
            f32::NEG_INFINITY,
        ];
        for x in f32s {
            assert_eq!(text(x), format!("{x}"), "{x:e}");
        }
        // Random bit patterns (every exponent, subnormals, NaNs), and every power of ten.
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200_000 {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let r = s.wrapping_mul(0x2545_f491_4f6c_dd1d);
            let (a, b) = (f64::from_bits(r), f32::from_bits((r >> 32) as u32));
            assert_eq!(text(a), format!("{a}"), "{r:#x}");
            assert_eq!(text(b), format!("{b}"), "{r:#x}");
            // Short decimals, as sensors write them.
            let c = (r % 2_000_001) as f64 / 1000.0 - 1000.0;
            assert_eq!(text(c), format!("{c}"));
        }
        // Halfway cases, where zmij and `Display` pick different shortest candidates.
        for x in [
            f32::from_bits(0xc99e7d7a),
            8388607.5,
            1048575.75,
            0.5,
            2.5,
            1.25,
        ] {
            assert_eq!(text(x), format!("{x}"), "{x:e}");
        }
        for x in [(1u64 << 50) as f64 + 0.25, 4503599627370495.5, 0.125, 2.5] {
            assert_eq!(text(x), format!("{x}"), "{x:e}");
        }
        // Floats with few bits after the point, where the halfway cases are.
        for m in 0..200_000u32 {
            for scale in [0.5f32, 0.25, 0.125, 0.0625] {
                let x = (8_000_000 + m * 37) as f32 * scale;
                assert_eq!(text(x), format!("{x}"), "{x:e}");
            }
            for scale in [0.5f64, 0.25, 0.125] {
                let x = (4_000_000_000_000_000u64 + u64::from(m) * 12_345) as f64 * scale;
                assert_eq!(text(x), format!("{x}"), "{x:e}");
            }
        }
        for e in -324..=308 {
            let x: f64 = format!("1e{e}").parse().unwrap();
            assert_eq!(text(x), format!("{x}"), "1e{e}");
        }
    }

    /// Every `f32` (about 20 minutes on one core): `cargo test --bin palpate every_f32 -- --ignored`.
    /// `PALPATE_F32_STRIDE` checks one float in that many.
    #[test]
    #[ignore]
    fn every_f32_is_written_as_display_writes_it() {
        let stride: usize = std::env::var("PALPATE_F32_STRIDE")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1);
        let mut out = Vec::new();
        let mut want = String::new();
        for bits in (0..=u32::MAX).step_by(stride) {
            let x = f32::from_bits(bits);
            out.clear();
            push(&mut out, x);
            want.clear();
            std::fmt::Write::write_fmt(&mut want, format_args!("{x}")).unwrap();
            assert_eq!(out, want.as_bytes(), "{bits:#x}");
        }
    }
}
