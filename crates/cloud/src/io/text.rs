//! Numbers as text, shared by the PCD and PLY text encodings: shortest round-trip formatting
//! (so text ↔ binary conversions are bit-exact) and parsing by scalar type.

use crate::ScalarType;

/// The shortest text that parses back to exactly `v` (`nan`, `inf`, `-inf` for non-finite).
///
/// Plain decimals in the everyday range, scientific notation for very small or large values
/// so that no number prints as dozens of zeros. Both forms are shortest round-trip.
pub fn fmt_f32(v: f32) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else if v != 0.0 && !(1e-4..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// [`fmt_f32`] for doubles.
pub fn fmt_f64(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else if v != 0.0 && !(1e-4..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Append the text of one little-endian element of type `scalar` to `out`.
pub fn push_value(out: &mut String, scalar: ScalarType, le: &[u8]) {
    use std::fmt::Write as _;
    let _ = match scalar {
        ScalarType::I8 => write!(out, "{}", le[0] as i8),
        ScalarType::U8 => write!(out, "{}", le[0]),
        ScalarType::I16 => write!(out, "{}", i16::from_le_bytes([le[0], le[1]])),
        ScalarType::U16 => write!(out, "{}", u16::from_le_bytes([le[0], le[1]])),
        ScalarType::I32 => write!(out, "{}", i32::from_le_bytes(arr4(le))),
        ScalarType::U32 => write!(out, "{}", u32::from_le_bytes(arr4(le))),
        ScalarType::I64 => write!(out, "{}", i64::from_le_bytes(arr8(le))),
        ScalarType::U64 => write!(out, "{}", u64::from_le_bytes(arr8(le))),
        ScalarType::F32 => {
            out.push_str(&fmt_f32(f32::from_le_bytes(arr4(le))));
            Ok(())
        }
        ScalarType::F64 => {
            out.push_str(&fmt_f64(f64::from_le_bytes(arr8(le))));
            Ok(())
        }
    };
}

/// Parse one token as `scalar` and append its little-endian bytes to `out`; `None` if the token
/// is not a number of that type (or does not fit in it).
pub fn parse_value(token: &str, scalar: ScalarType, out: &mut Vec<u8>) -> Option<()> {
    match scalar {
        ScalarType::I8 => out.push(token.parse::<i8>().ok()? as u8),
        ScalarType::U8 => out.push(token.parse::<u8>().ok()?),
        ScalarType::I16 => out.extend_from_slice(&token.parse::<i16>().ok()?.to_le_bytes()),
        ScalarType::U16 => out.extend_from_slice(&token.parse::<u16>().ok()?.to_le_bytes()),
        ScalarType::I32 => out.extend_from_slice(&token.parse::<i32>().ok()?.to_le_bytes()),
        ScalarType::U32 => out.extend_from_slice(&token.parse::<u32>().ok()?.to_le_bytes()),
        ScalarType::I64 => out.extend_from_slice(&token.parse::<i64>().ok()?.to_le_bytes()),
        ScalarType::U64 => out.extend_from_slice(&token.parse::<u64>().ok()?.to_le_bytes()),
        ScalarType::F32 => out.extend_from_slice(&token.parse::<f32>().ok()?.to_le_bytes()),
        ScalarType::F64 => out.extend_from_slice(&token.parse::<f64>().ok()?.to_le_bytes()),
    }
    Some(())
}

/// Read one little-endian element as `f64` (exact for every type but 64-bit integers beyond 2^53).
pub fn value_f64(scalar: ScalarType, le: &[u8]) -> f64 {
    match scalar {
        ScalarType::I8 => f64::from(le[0] as i8),
        ScalarType::U8 => f64::from(le[0]),
        ScalarType::I16 => f64::from(i16::from_le_bytes([le[0], le[1]])),
        ScalarType::U16 => f64::from(u16::from_le_bytes([le[0], le[1]])),
        ScalarType::I32 => f64::from(i32::from_le_bytes(arr4(le))),
        ScalarType::U32 => f64::from(u32::from_le_bytes(arr4(le))),
        ScalarType::I64 => i64::from_le_bytes(arr8(le)) as f64,
        ScalarType::U64 => u64::from_le_bytes(arr8(le)) as f64,
        ScalarType::F32 => f64::from(f32::from_le_bytes(arr4(le))),
        ScalarType::F64 => f64::from_le_bytes(arr8(le)),
    }
}

pub(crate) fn arr4(b: &[u8]) -> [u8; 4] {
    [b[0], b[1], b[2], b[3]]
}

pub(crate) fn arr8(b: &[u8]) -> [u8; 8] {
    [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_print_short_and_parse_back_bit_exact() {
        assert_eq!(fmt_f32(0.1), "0.1");
        assert_eq!(fmt_f32(1e-40), "1e-40");
        assert_eq!(fmt_f32(-0.0), "-0");
        assert_eq!(fmt_f32(f32::NAN), "nan");
        assert_eq!(fmt_f32(f32::NEG_INFINITY), "-inf");
        let awkward = [
            0.1f32,
            1.0 / 3.0,
            f32::MIN_POSITIVE,
            f32::MAX,
            f32::MIN,
            1e-45,
            -0.0,
            16_777_217.0,
            1e16,
            9.999e-5,
        ];
        for v in awkward {
            let back: f32 = fmt_f32(v).parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:e} -> {}", fmt_f32(v));
        }
        for v in [0.1f64, 1.0 / 3.0, f64::MIN_POSITIVE, 5e-324, f64::MAX] {
            let back: f64 = fmt_f64(v).parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits());
        }
    }

    #[test]
    fn integers_are_range_checked() {
        let mut out = Vec::new();
        assert!(parse_value("255", ScalarType::U8, &mut out).is_some());
        assert!(parse_value("256", ScalarType::U8, &mut out).is_none());
        assert!(parse_value("-1", ScalarType::U32, &mut out).is_none());
        assert!(parse_value("-128", ScalarType::I8, &mut out).is_some());
        assert!(parse_value("1.5", ScalarType::I32, &mut out).is_none());
        assert_eq!(out, vec![255, 128]);
    }
}
