//! CiA 301's basic data types as a technician types and reads them: a value's text to its
//! little-endian bytes, every number range-checked and finite, and bytes back to text.

use std::fmt;

/// A CiA 301 basic data type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataType {
    /// BOOLEAN (one byte, 0 or 1).
    Boolean,
    /// INTEGER8.
    I8,
    /// INTEGER16.
    I16,
    /// INTEGER32.
    I32,
    /// INTEGER64.
    I64,
    /// UNSIGNED8.
    U8,
    /// UNSIGNED16.
    U16,
    /// UNSIGNED32.
    U32,
    /// UNSIGNED64.
    U64,
    /// REAL32.
    F32,
    /// REAL64.
    F64,
    /// VISIBLE_STRING.
    VisibleString,
    /// OCTET_STRING.
    OctetString,
    /// DOMAIN.
    Domain,
}

/// The names a type is given by, the first the one shown; cocomm's (`r32`, `vs`, `os`, `d`)
/// are taken too.
const NAMES: [(DataType, &[&str]); 14] = [
    (DataType::Boolean, &["bool", "b"]),
    (DataType::I8, &["i8"]),
    (DataType::I16, &["i16"]),
    (DataType::I32, &["i32"]),
    (DataType::I64, &["i64"]),
    (DataType::U8, &["u8"]),
    (DataType::U16, &["u16"]),
    (DataType::U32, &["u32"]),
    (DataType::U64, &["u64"]),
    (DataType::F32, &["f32", "r32"]),
    (DataType::F64, &["f64", "r64"]),
    (DataType::VisibleString, &["string", "vs"]),
    (DataType::OctetString, &["octets", "os"]),
    (DataType::Domain, &["domain", "d"]),
];

/// A value or a type name that cannot be used, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ValueError(pub String);

impl fmt::Display for ValueError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ValueError {}

impl DataType {
    /// The type of a name (`u16`, `string`, ...), or an error listing the names.
    pub fn from_name(name: &str) -> Result<DataType, ValueError> {
        NAMES.iter().find(|(_, names)| names.contains(&name)).map(|(t, _)| *t).ok_or_else(|| {
            let known: Vec<&str> = NAMES.iter().map(|(_, names)| names[0]).collect();
            ValueError(format!("no data type '{name}' (hint: one of {})", known.join(", ")))
        })
    }

    /// The type's name.
    pub fn name(self) -> &'static str {
        NAMES.iter().find(|(t, _)| *t == self).map_or("?", |(_, names)| names[0])
    }

    /// The fixed size in bytes, `None` for the strings and DOMAIN.
    pub fn size(self) -> Option<usize> {
        Some(match self {
            DataType::Boolean | DataType::I8 | DataType::U8 => 1,
            DataType::I16 | DataType::U16 => 2,
            DataType::I32 | DataType::U32 | DataType::F32 => 4,
            DataType::I64 | DataType::U64 | DataType::F64 => 8,
            DataType::VisibleString | DataType::OctetString | DataType::Domain => return None,
        })
    }

    /// The bytes of a value written as text: integers in decimal or 0x-hex, reals finite,
    /// booleans `true`/`false`/`1`/`0`, octet strings and domains as hex digits.
    pub fn encode(self, text: &str) -> Result<Vec<u8>, ValueError> {
        let bad = |why: &str| ValueError(format!("'{text}' is not a value of type {}: {why}", self.name()));
        let bytes = match self {
            DataType::Boolean => match text {
                "true" | "1" => vec![1],
                "false" | "0" => vec![0],
                _ => return Err(bad("true, false, 1 or 0")),
            },
            DataType::I8 | DataType::I16 | DataType::I32 | DataType::I64 => {
                let size = self.size().unwrap_or(8);
                let value = signed(text).ok_or_else(|| bad("not an integer"))?;
                let limit = 1i128 << (size * 8 - 1);
                if !(-limit..limit).contains(&value) {
                    return Err(bad(&format!("outside {}..={}", -limit, limit - 1)));
                }
                value.to_le_bytes()[..size].to_vec()
            }
            DataType::U8 | DataType::U16 | DataType::U32 | DataType::U64 => {
                let size = self.size().unwrap_or(8);
                let value = signed(text).ok_or_else(|| bad("not an integer"))?;
                let limit = 1i128 << (size * 8);
                if !(0..limit).contains(&value) {
                    return Err(bad(&format!("outside 0..={}", limit - 1)));
                }
                value.to_le_bytes()[..size].to_vec()
            }
            DataType::F32 | DataType::F64 => {
                let value: f64 = text.parse().map_err(|_| bad("not a number"))?;
                if !value.is_finite() || (self == DataType::F32 && !(value as f32).is_finite()) {
                    return Err(bad("not finite"));
                }
                let subnormal = match self {
                    DataType::F32 => value != 0.0 && !(value as f32).is_normal(),
                    _ => value != 0.0 && !value.is_normal(),
                };
                if subnormal {
                    let why = "too small to be written as a normal number of this type: it would round to 0 or lose its precision";
                    return Err(bad(why));
                }
                match self {
                    DataType::F32 => (value as f32).to_le_bytes().to_vec(),
                    _ => value.to_le_bytes().to_vec(),
                }
            }
            DataType::VisibleString => {
                if !text.bytes().all(|b| (0x20..0x7F).contains(&b)) {
                    return Err(bad("a visible string holds printable ASCII only"));
                }
                text.as_bytes().to_vec()
            }
            DataType::OctetString | DataType::Domain => {
                hex(text).ok_or_else(|| bad("an even number of hex digits"))?
            }
        };
        Ok(bytes)
    }

    /// The value of its bytes, as text; a fixed-size type of the wrong length is an error.
    pub fn decode(self, bytes: &[u8]) -> Result<String, ValueError> {
        if let Some(size) = self.size().filter(|size| *size != bytes.len()) {
            return Err(ValueError(format!(
                "{} bytes ({}) where type {} has {size} (hint: read it as octets, or with the type the device's EDS gives)",
                bytes.len(),
                to_hex(bytes),
                self.name()
            )));
        }
        let mut wide = [0u8; 8];
        wide[..bytes.len().min(8)].copy_from_slice(&bytes[..bytes.len().min(8)]);
        let unsigned = u64::from_le_bytes(wide);
        let shift = 64 - 8 * bytes.len().clamp(1, 8) as u32;
        Ok(match self {
            DataType::Boolean => (unsigned != 0).to_string(),
            DataType::I8 | DataType::I16 | DataType::I32 | DataType::I64 => {
                (((unsigned << shift) as i64) >> shift).to_string()
            }
            DataType::U8 | DataType::U16 | DataType::U32 | DataType::U64 => unsigned.to_string(),
            DataType::F32 => f32::from_le_bytes([wide[0], wide[1], wide[2], wide[3]]).to_string(),
            DataType::F64 => f64::from_bits(unsigned).to_string(),
            DataType::VisibleString => bytes.escape_ascii().to_string(),
            DataType::OctetString | DataType::Domain => to_hex(bytes),
        })
    }
}

/// An integer in decimal or `0x` hex, with an optional minus sign.
fn signed(text: &str) -> Option<i128> {
    let (negative, digits) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text),
    };
    let magnitude = match digits.strip_prefix("0x").or_else(|| digits.strip_prefix("0X")) {
        Some(hex) => i128::from_str_radix(hex, 16).ok()?,
        None if digits.bytes().all(|b| b.is_ascii_digit()) => digits.parse().ok()?,
        None => return None,
    };
    Some(if negative { -magnitude } else { magnitude })
}

fn hex(text: &str) -> Option<Vec<u8>> {
    let digits: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    if !digits.len().is_multiple_of(2) {
        return None;
    }
    digits.chunks_exact(2).map(|pair| u8::from_str_radix(std::str::from_utf8(pair).ok()?, 16).ok()).collect()
}

/// Bytes as upper-case hex digits.
pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02X}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_basic_type_encodes_little_endian_and_decodes_back() {
        let cases: [(DataType, &str, &[u8]); 14] = [
            (DataType::Boolean, "true", &[1]),
            (DataType::Boolean, "false", &[0]),
            (DataType::I8, "-128", &[0x80]),
            (DataType::I16, "-2", &[0xFE, 0xFF]),
            (DataType::I32, "-100000", &[0x60, 0x79, 0xFE, 0xFF]),
            (DataType::I64, "-1", &[0xFF; 8]),
            (DataType::U8, "255", &[0xFF]),
            (DataType::U16, "1000", &[0xE8, 0x03]),
            (DataType::U32, "305419896", &[0x78, 0x56, 0x34, 0x12]),
            (DataType::U64, "18446744073709551615", &[0xFF; 8]),
            (DataType::F32, "1.5", &[0, 0, 0xC0, 0x3F]),
            (DataType::F64, "-0.25", &[0, 0, 0, 0, 0, 0, 0xD0, 0xBF]),
            (DataType::VisibleString, "bow plane", b"bow plane"),
            (DataType::OctetString, "DEADBEEF", &[0xDE, 0xAD, 0xBE, 0xEF]),
        ];
        for (data_type, text, bytes) in cases {
            assert_eq!(data_type.encode(text).unwrap(), bytes, "{text} as {}", data_type.name());
            assert_eq!(data_type.decode(bytes).unwrap(), text, "{}", data_type.name());
        }
        assert_eq!(DataType::U32.encode("0x12345678").unwrap(), [0x78, 0x56, 0x34, 0x12]);
    }

    #[test]
    fn out_of_range_non_finite_and_misfit_values_are_refused_by_name() {
        let error = |t: DataType, text: &str| t.encode(text).unwrap_err().to_string();
        assert_eq!(error(DataType::U8, "256"), "'256' is not a value of type u8: outside 0..=255");
        assert_eq!(error(DataType::I8, "128"), "'128' is not a value of type i8: outside -128..=127");
        assert_eq!(error(DataType::U16, "-1"), "'-1' is not a value of type u16: outside 0..=65535");
        assert_eq!(error(DataType::U32, "12e3"), "'12e3' is not a value of type u32: not an integer");
        assert_eq!(error(DataType::I16, "--5"), "'--5' is not a value of type i16: not an integer");
        assert_eq!(error(DataType::F64, "nan"), "'nan' is not a value of type f64: not finite");
        assert_eq!(error(DataType::F32, "1e39"), "'1e39' is not a value of type f32: not finite");
        for tiny in ["1e-50", "1e-40", "-1e-45"] {
            assert!(
                error(DataType::F32, tiny).contains("too small to be written as a normal number"),
                "{tiny}"
            );
        }
        assert!(error(DataType::F64, "1e-320").contains("too small"));
        assert_eq!(DataType::F32.encode("0").unwrap(), vec![0, 0, 0, 0], "zero itself is a value");
        assert_eq!(
            error(DataType::OctetString, "ABC"),
            "'ABC' is not a value of type octets: an even number of hex digits"
        );
        assert!(error(DataType::VisibleString, "tür").contains("printable ASCII only"));
        assert_eq!(
            DataType::U32.decode(&[1, 2, 3]).unwrap_err().to_string(),
            "3 bytes (010203) where type u32 has 4 (hint: read it as octets, or with the type the device's EDS gives)"
        );
        assert_eq!(
            DataType::from_name("float").unwrap_err().to_string(),
            "no data type 'float' (hint: one of bool, i8, i16, i32, i64, u8, u16, u32, u64, f32, f64, string, octets, domain)"
        );
        assert_eq!(DataType::from_name("r32").unwrap(), DataType::F32);
    }
}
