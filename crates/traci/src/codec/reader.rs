//! Decoding, bounds-checked: values, commands and messages.

use super::Value;
use crate::constants::*;
use crate::error::{Result, TraciError};

/// Deepest nesting of compound values the [`Reader`] accepts (guards the stack).
pub const MAX_COMPOUND_DEPTH: usize = 16;

/// Reads big-endian TraCI data from a byte slice, bounds-checked.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Reader { data, pos: 0 }
    }

    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// True when everything was read.
    pub fn is_empty(&self) -> bool {
        self.remaining() == 0
    }

    /// The id of the next command (either form), without consuming it.
    pub fn peek_command_id(&self) -> Option<u8> {
        self.clone().command().ok().map(|(id, _)| id)
    }

    /// The next `n` raw bytes.
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.data.len());
        match end {
            Some(end) => {
                let out = &self.data[self.pos..end];
                self.pos = end;
                Ok(out)
            }
            None => Err(TraciError::protocol(format!(
                "truncated input: {n} bytes needed at offset {}, only {} left",
                self.pos,
                self.remaining()
            ))),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let mut out = [0; N];
        out.copy_from_slice(self.bytes(N)?);
        Ok(out)
    }

    /// An unsigned byte.
    pub fn ubyte(&mut self) -> Result<u8> {
        Ok(self.array::<1>()?[0])
    }

    /// A signed byte.
    pub fn byte(&mut self) -> Result<i8> {
        Ok(i8::from_be_bytes(self.array()?))
    }

    /// A 32-bit integer.
    pub fn int(&mut self) -> Result<i32> {
        Ok(i32::from_be_bytes(self.array()?))
    }

    /// A double.
    pub fn double(&mut self) -> Result<f64> {
        Ok(f64::from_be_bytes(self.array()?))
    }

    /// A non-negative i32 count or length.
    fn count(&mut self, what: &str) -> Result<usize> {
        let n = self.int()?;
        usize::try_from(n).map_err(|_| TraciError::protocol(format!("negative {what} length {n}")))
    }

    /// A string (i32 length + UTF-8).
    pub fn string(&mut self) -> Result<String> {
        let n = self.count("string")?;
        let bytes = self.bytes(n)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| TraciError::protocol("string is not valid UTF-8"))
    }

    /// A string list.
    pub fn string_list(&mut self) -> Result<Vec<String>> {
        let n = self.count("string list")?;
        // Each string takes at least 4 bytes: never pre-allocate more than the input can hold.
        let mut out = Vec::with_capacity(n.min(self.remaining() / 4));
        for _ in 0..n {
            out.push(self.string()?);
        }
        Ok(out)
    }

    /// A double list.
    pub fn double_list(&mut self) -> Result<Vec<f64>> {
        let n = self.count("double list")?;
        let mut out = Vec::with_capacity(n.min(self.remaining() / 8));
        for _ in 0..n {
            out.push(self.double()?);
        }
        Ok(out)
    }

    /// A color (RGBA).
    pub fn color(&mut self) -> Result<[u8; 4]> {
        self.array()
    }

    /// A typed value: a tag, then the value.
    pub fn value(&mut self) -> Result<Value> {
        self.value_at_depth(0)
    }

    fn value_at_depth(&mut self, depth: usize) -> Result<Value> {
        let tag = self.ubyte()?;
        self.value_of_type_at_depth(tag, depth)
    }

    fn value_of_type_at_depth(&mut self, tag: u8, depth: usize) -> Result<Value> {
        Ok(match tag {
            TYPE_UBYTE => Value::UByte(self.ubyte()?),
            TYPE_BYTE => Value::Byte(self.byte()?),
            TYPE_INTEGER => Value::Int(self.int()?),
            TYPE_DOUBLE => Value::Double(self.double()?),
            TYPE_STRING => Value::String(self.string()?),
            TYPE_STRINGLIST => Value::StringList(self.string_list()?),
            TYPE_DOUBLELIST => Value::DoubleList(self.double_list()?),
            TYPE_COLOR => Value::Color(self.color()?),
            TYPE_COMPOUND => {
                if depth >= MAX_COMPOUND_DEPTH {
                    return Err(TraciError::protocol("compound values nested too deeply"));
                }
                let n = self.count("compound")?;
                // Each item takes at least 2 bytes (tag + ubyte).
                let mut items = Vec::with_capacity(n.min(self.remaining() / 2));
                for _ in 0..n {
                    items.push(self.value_at_depth(depth + 1)?);
                }
                Value::Compound(items)
            }
            other => {
                return Err(TraciError::protocol(format!(
                    "unknown type tag 0x{other:02X} at offset {}",
                    self.pos.saturating_sub(1)
                )));
            }
        })
    }

    /// A command in either length form: returns its id and a reader over its body.
    pub fn command(&mut self) -> Result<(u8, Reader<'a>)> {
        let first = self.ubyte()?;
        let (len, header) = if first == 0 {
            (i64::from(self.int()?), 5)
        } else {
            (i64::from(first), 1)
        };
        if len < header + 1 {
            return Err(TraciError::protocol(format!(
                "command length {len} is shorter than its {}-byte header",
                header + 1
            )));
        }
        let id = self.ubyte()?;
        // len - header - 1 is in 0..=i32::MAX, so it fits in usize.
        let body_len = usize::try_from(len - header - 1)
            .map_err(|_| TraciError::protocol("command length out of range"))?;
        let body = self.bytes(body_len)?;
        Ok((id, Reader::new(body)))
    }

    /// A message: `i32 total_len` (incl. itself) and a reader over the commands it holds.
    pub fn message(&mut self) -> Result<Reader<'a>> {
        let len = self.int()?;
        let body_len = usize::try_from(len)
            .ok()
            .and_then(|l| l.checked_sub(4))
            .ok_or_else(|| TraciError::protocol(format!("message length {len} is below 4")))?;
        Ok(Reader::new(self.bytes(body_len)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Writer;

    fn round_trip(v: Value) {
        let mut w = Writer::new();
        w.value(&v);
        let bytes = w.into_bytes();
        let mut r = Reader::new(&bytes);
        assert_eq!(r.value().unwrap(), v);
        assert!(r.is_empty());
        // Every strict prefix is truncated input: an error, never a panic.
        for cut in 0..bytes.len() {
            let mut r = Reader::new(&bytes[..cut]);
            assert!(
                matches!(r.value(), Err(TraciError::Protocol(_))),
                "prefix {cut} of {v:?}"
            );
        }
    }

    #[test]
    fn every_type_round_trips() {
        round_trip(Value::UByte(0xFE));
        round_trip(Value::Byte(-3));
        round_trip(Value::Int(-1073741824));
        round_trip(Value::Double(1.5e-3));
        round_trip(Value::Double(INVALID_DOUBLE_VALUE));
        round_trip(Value::String(String::new()));
        round_trip(Value::String("W2C_0 ü".into()));
        round_trip(Value::StringList(vec![]));
        round_trip(Value::StringList(vec![
            "a".into(),
            "".into(),
            "N2C_1".into(),
        ]));
        round_trip(Value::DoubleList(vec![0.0, -1.25, 7e10]));
        round_trip(Value::Color([255, 0, 128, 7]));
        round_trip(Value::Compound(vec![
            Value::Int(2),
            Value::String("x".into()),
            Value::Compound(vec![Value::Double(3.0), Value::Color([1, 2, 3, 4])]),
        ]));
    }

    #[test]
    fn exact_encodings() {
        let mut w = Writer::new();
        w.value(&Value::Int(22))
            .value(&Value::String("ab".into()))
            .value(&Value::Double(1.0));
        assert_eq!(
            w.as_bytes(),
            [
                0x09, 0, 0, 0, 22, //
                0x0C, 0, 0, 0, 2, b'a', b'b', //
                0x0B, 0x3F, 0xF0, 0, 0, 0, 0, 0, 0
            ]
        );
    }

    #[test]
    fn malformed_input_is_a_protocol_error() {
        let cases: &[&[u8]] = &[
            &[],                                   // nothing
            &[0, 0, 0],                            // short int
            &[0x0C, 0xFF, 0xFF, 0xFF, 0xFF],       // negative string length
            &[0x0C, 0x7F, 0xFF, 0xFF, 0xFF, b'a'], // string longer than the input
            &[0x0E, 0, 0, 0, 9, 0, 0, 0, 0],       // list longer than the input
            &[0x0C, 0, 0, 0, 1, 0xFF],             // invalid UTF-8
            &[0x99, 1, 2, 3],                      // unknown tag
        ];
        for case in cases {
            assert!(
                matches!(Reader::new(case).value(), Err(TraciError::Protocol(_))),
                "{case:?}"
            );
        }
        let commands: &[&[u8]] = &[
            &[5, 0xA3, 0],                   // body shorter than len
            &[1, 0xA3],                      // len below header
            &[0, 0, 0, 0, 5, 0xA3],          // long len below header
            &[0, 0xFF, 0xFF, 0xFF, 0xFF, 1], // negative long len
            &[0, 0, 0, 1, 0, 0xB3, 1, 2, 3], // long body truncated
        ];
        for case in commands {
            assert!(
                matches!(Reader::new(case).command(), Err(TraciError::Protocol(_))),
                "{case:?}"
            );
        }
        for case in [
            &[0u8, 0, 0, 2][..],
            &[0, 0, 0, 9, 1],
            &[0xFF, 0xFF, 0xFF, 0xFF],
        ] {
            assert!(matches!(
                Reader::new(case).message(),
                Err(TraciError::Protocol(_))
            ));
        }
    }

    #[test]
    fn deep_compounds_are_rejected() {
        let mut bytes = Vec::new();
        for _ in 0..10_000 {
            bytes.extend_from_slice(&[TYPE_COMPOUND, 0, 0, 0, 1]);
        }
        bytes.extend_from_slice(&[TYPE_UBYTE, 1]);
        assert!(matches!(
            Reader::new(&bytes).value(),
            Err(TraciError::Protocol(_))
        ));
    }
}
