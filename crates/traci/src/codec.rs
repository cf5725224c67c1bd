//! Big-endian encoding of TraCI values, commands, statuses and messages.
//!
//! * A **message** is `i32 total_len` (counting its own 4 bytes) followed by commands.
//! * A **command** is `u8 len, u8 id, body` with `len = 2 + |body| <= 255` (short form) or
//!   `0x00, i32 len, u8 id, body` with `len = 6 + |body|` (long form).
//! * A **typed value** is a one-byte type tag followed by the value.
//!
//! The [`Reader`] never panics: every read is bounds-checked and truncated or malformed input
//! gives [`TraciError::Protocol`].

use crate::constants::*;
use crate::error::{Result, TraciError};

/// Deepest nesting of compound values the [`Reader`] accepts (guards the stack).
pub const MAX_COMPOUND_DEPTH: usize = 16;

/// A typed TraCI value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `0x07` unsigned byte.
    UByte(u8),
    /// `0x08` signed byte.
    Byte(i8),
    /// `0x09` 32-bit integer.
    Int(i32),
    /// `0x0B` double.
    Double(f64),
    /// `0x0C` string.
    String(String),
    /// `0x0E` string list.
    StringList(Vec<String>),
    /// `0x0F` compound: a list of typed values.
    Compound(Vec<Value>),
    /// `0x10` double list.
    DoubleList(Vec<f64>),
    /// `0x11` color, RGBA.
    Color([u8; 4]),
}

impl Value {
    /// The TraCI type tag of this value.
    pub fn type_tag(&self) -> u8 {
        match self {
            Value::UByte(_) => TYPE_UBYTE,
            Value::Byte(_) => TYPE_BYTE,
            Value::Int(_) => TYPE_INTEGER,
            Value::Double(_) => TYPE_DOUBLE,
            Value::String(_) => TYPE_STRING,
            Value::StringList(_) => TYPE_STRINGLIST,
            Value::Compound(_) => TYPE_COMPOUND,
            Value::DoubleList(_) => TYPE_DOUBLELIST,
            Value::Color(_) => TYPE_COLOR,
        }
    }

    /// A short name of the type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::UByte(_) => "ubyte",
            Value::Byte(_) => "byte",
            Value::Int(_) => "int",
            Value::Double(_) => "double",
            Value::String(_) => "string",
            Value::StringList(_) => "stringlist",
            Value::Compound(_) => "compound",
            Value::DoubleList(_) => "doublelist",
            Value::Color(_) => "color",
        }
    }

    /// The value of a `Double`.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(v) => Some(*v),
            _ => None,
        }
    }

    /// The value of an `Int` (or a widened `Byte`/`UByte`).
    pub fn as_i32(&self) -> Option<i32> {
        match self {
            Value::Int(v) => Some(*v),
            Value::Byte(v) => Some(i32::from(*v)),
            Value::UByte(v) => Some(i32::from(*v)),
            _ => None,
        }
    }

    /// The value of a `String`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The value of a `StringList`.
    pub fn as_string_list(&self) -> Option<&[String]> {
        match self {
            Value::StringList(v) => Some(v),
            _ => None,
        }
    }

    /// Consumes a `String`.
    pub fn into_string(self) -> Option<String> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// Consumes a `StringList`.
    pub fn into_string_list(self) -> Option<Vec<String>> {
        match self {
            Value::StringList(v) => Some(v),
            _ => None,
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Double(v)
    }
}

impl From<i32> for Value {
    fn from(v: i32) -> Self {
        Value::Int(v)
    }
}

impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(v.to_owned())
    }
}

impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::String(v)
    }
}

/// Converts a length to the i32 TraCI uses.
///
/// # Panics
/// If `n > i32::MAX` (no TraCI peer accepts such sizes; the client refuses long strings first).
fn len_i32(n: usize) -> i32 {
    i32::try_from(n).expect("TraCI lengths are limited to i32::MAX bytes")
}

/// Appends big-endian TraCI data to a byte buffer.
///
/// Methods are named after the TraCI types and chain:
/// `w.ubyte(0x14).string("W2C_0")`.
#[derive(Debug, Default, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes written so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf
    }

    /// Consumes the writer, returning its bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// Number of bytes written.
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// True if nothing was written.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Forgets everything written (keeps the allocation).
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// Appends raw bytes.
    pub fn raw(&mut self, bytes: &[u8]) -> &mut Self {
        self.buf.extend_from_slice(bytes);
        self
    }

    /// An unsigned byte (no tag).
    pub fn ubyte(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    /// A signed byte (no tag).
    pub fn byte(&mut self, v: i8) -> &mut Self {
        self.buf.extend_from_slice(&v.to_be_bytes());
        self
    }

    /// A 32-bit integer (no tag).
    pub fn int(&mut self, v: i32) -> &mut Self {
        self.buf.extend_from_slice(&v.to_be_bytes());
        self
    }

    /// A double (no tag).
    pub fn double(&mut self, v: f64) -> &mut Self {
        self.buf.extend_from_slice(&v.to_be_bytes());
        self
    }

    /// A string: i32 byte length + UTF-8 (no tag).
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.int(len_i32(s.len()));
        self.raw(s.as_bytes())
    }

    /// A string list: i32 count + strings (no tag).
    pub fn string_list<S: AsRef<str>>(&mut self, list: &[S]) -> &mut Self {
        self.int(len_i32(list.len()));
        for s in list {
            self.string(s.as_ref());
        }
        self
    }

    /// A double list: i32 count + doubles (no tag).
    pub fn double_list(&mut self, list: &[f64]) -> &mut Self {
        self.int(len_i32(list.len()));
        for v in list {
            self.double(*v);
        }
        self
    }

    /// A color: four bytes RGBA (no tag).
    pub fn color(&mut self, rgba: [u8; 4]) -> &mut Self {
        self.raw(&rgba)
    }

    /// A compound: i32 count + typed items (no tag).
    pub fn compound(&mut self, items: &[Value]) -> &mut Self {
        self.int(len_i32(items.len()));
        for item in items {
            self.value(item);
        }
        self
    }

    /// A typed value: its tag, then its encoding.
    pub fn value(&mut self, v: &Value) -> &mut Self {
        self.ubyte(v.type_tag());
        match v {
            Value::UByte(x) => self.ubyte(*x),
            Value::Byte(x) => self.byte(*x),
            Value::Int(x) => self.int(*x),
            Value::Double(x) => self.double(*x),
            Value::String(s) => self.string(s),
            Value::StringList(l) => self.string_list(l),
            Value::Compound(items) => self.compound(items),
            Value::DoubleList(l) => self.double_list(l),
            Value::Color(c) => self.color(*c),
        }
    }

    /// A command whose body is written by `body`; the short form is used when the whole
    /// command fits in 255 bytes, the long form otherwise.
    pub fn command(&mut self, id: u8, body: impl FnOnce(&mut Writer)) -> &mut Self {
        let start = self.buf.len();
        self.buf.extend_from_slice(&[0, id]);
        body(self);
        let len = self.buf.len() - start;
        match u8::try_from(len) {
            Ok(short) => self.buf[start] = short,
            Err(_) => {
                // Long form: the 0x00 marker stays, the i32 length (incl. its 4 bytes) follows it.
                let long = len_i32(len + 4).to_be_bytes();
                self.buf.splice(start + 1..start + 1, long);
            }
        }
        self
    }

    /// A command with an already encoded body (short or long form as needed).
    pub fn command_bytes(&mut self, id: u8, body: &[u8]) -> &mut Self {
        self.command(id, |w| {
            w.raw(body);
        })
    }

    /// A command always in the long form (as SUMO writes subscription responses).
    pub fn command_long(&mut self, id: u8, body: &[u8]) -> &mut Self {
        self.ubyte(0)
            .int(len_i32(body.len() + 6))
            .ubyte(id)
            .raw(body)
    }
}

/// Wraps encoded commands into a message: `i32 total_len` (incl. its 4 bytes), then the commands.
pub fn frame_message(commands: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(commands.len() + 4);
    out.extend_from_slice(&len_i32(commands.len() + 4).to_be_bytes());
    out.extend_from_slice(commands);
    out
}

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

    /// Offset of the next byte.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// True when everything was read.
    pub fn is_empty(&self) -> bool {
        self.remaining() == 0
    }

    /// The next byte, without consuming it.
    pub fn peek_ubyte(&self) -> Option<u8> {
        self.data.get(self.pos).copied()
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

    /// A value of the given type (the tag was already read).
    pub fn value_of_type(&mut self, tag: u8) -> Result<Value> {
        self.value_of_type_at_depth(tag, 0)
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

/// The status SUMO sends back for every command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    /// Id of the command this status answers.
    pub command: u8,
    /// `0x00` OK, `0x01` not implemented, `0xFF` error.
    pub result: u8,
    /// Description (empty when OK).
    pub description: String,
}

impl Status {
    /// Reads a status command: `len, cmd_id, u8 result, string description`.
    pub fn read(r: &mut Reader<'_>) -> Result<Status> {
        let (command, mut body) = r.command()?;
        let result = body.ubyte()?;
        let description = body.string()?;
        Ok(Status {
            command,
            result,
            description,
        })
    }

    /// Writes this status as a command (used by tests and fake servers).
    pub fn write(&self, w: &mut Writer) {
        w.command(self.command, |w| {
            w.ubyte(self.result).string(&self.description);
        });
    }

    /// `Ok(())` for an OK status, [`TraciError::Command`] for errors and "not implemented",
    /// [`TraciError::Protocol`] for unknown result codes.
    pub fn into_result(self) -> Result<()> {
        match self.result {
            RTYPE_OK => Ok(()),
            RTYPE_ERR => Err(TraciError::Command {
                command: self.command,
                description: self.description,
            }),
            RTYPE_NOTIMPLEMENTED => Err(TraciError::Command {
                command: self.command,
                description: format!("not implemented: {}", self.description),
            }),
            other => Err(TraciError::protocol(format!(
                "unknown status result 0x{other:02X} for command 0x{:02X}",
                self.command
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn short_command_form() {
        let mut w = Writer::new();
        w.command(0xA3, |w| {
            w.ubyte(0x14).string("W2C_0");
        });
        let expected = [
            12, 0xA3, 0x14, 0, 0, 0, 5, b'W', b'2', b'C', b'_', b'0', //
        ];
        assert_eq!(w.as_bytes(), expected);
        let mut r = Reader::new(w.as_bytes());
        let (id, mut body) = r.command().unwrap();
        assert_eq!(id, 0xA3);
        assert_eq!(body.ubyte().unwrap(), 0x14);
        assert_eq!(body.string().unwrap(), "W2C_0");
        assert!(body.is_empty() && r.is_empty());
    }

    #[test]
    fn boundary_between_short_and_long_form() {
        // 253 body bytes -> 255 total: still short.
        let mut w = Writer::new();
        w.command_bytes(0x42, &[7; 253]);
        assert_eq!(w.len(), 255);
        assert_eq!(w.as_bytes()[..2], [255, 0x42]);
        // 254 body bytes -> 256 in short form: long form, 260 bytes.
        let mut w = Writer::new();
        w.command_bytes(0x42, &[7; 254]);
        assert_eq!(w.len(), 260);
        assert_eq!(w.as_bytes()[..6], [0, 0, 0, 1, 4, 0x42]);
        let mut r = Reader::new(w.as_bytes());
        let (id, body) = r.command().unwrap();
        assert_eq!((id, body.remaining()), (0x42, 254));
        assert!(r.is_empty());
    }

    #[test]
    fn long_form_reply_just_over_255_bytes() {
        // A lane-ids get response (0xB3) whose string list pushes it past 255 bytes.
        let ids: Vec<String> = (0..30).map(|i| format!("vehicle_{i:03}")).collect();
        let mut body = Writer::new();
        body.ubyte(0x12)
            .string("W2C_0")
            .value(&Value::StringList(ids.clone()));
        let mut w = Writer::new();
        w.command_long(0xB3, body.as_bytes());
        assert!(w.len() > 255);
        // Writer::command picks the long form by itself and produces the same bytes.
        let mut auto = Writer::new();
        auto.command_bytes(0xB3, body.as_bytes());
        assert_eq!(auto.as_bytes(), w.as_bytes());

        let mut r = Reader::new(w.as_bytes());
        let (id, mut b) = r.command().unwrap();
        assert_eq!(id, 0xB3);
        assert_eq!(b.ubyte().unwrap(), 0x12);
        assert_eq!(b.string().unwrap(), "W2C_0");
        assert_eq!(b.value().unwrap(), Value::StringList(ids));
    }

    #[test]
    fn long_form_is_accepted_for_small_commands() {
        let mut w = Writer::new();
        w.command_long(0x02, &[1, 2]);
        assert_eq!(w.as_bytes(), [0, 0, 0, 0, 8, 0x02, 1, 2]);
        let (id, body) = Reader::new(w.as_bytes()).command().unwrap();
        assert_eq!((id, body.remaining()), (0x02, 2));
    }

    #[test]
    fn message_framing() {
        let mut w = Writer::new();
        w.command(0x00, |_| {});
        let msg = frame_message(w.as_bytes());
        assert_eq!(msg, [0, 0, 0, 6, 2, 0x00]);
        let mut r = Reader::new(&msg);
        let mut body = r.message().unwrap();
        assert_eq!(body.command().unwrap().0, 0x00);
        assert!(body.is_empty() && r.is_empty());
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

    #[test]
    fn status_results() {
        let ok = [7, 0xAB, 0x00, 0, 0, 0, 0];
        assert!(
            Status::read(&mut Reader::new(&ok))
                .unwrap()
                .into_result()
                .is_ok()
        );

        let mut w = Writer::new();
        w.command(0xA3, |w| {
            w.ubyte(RTYPE_ERR).string("Lane 'nope' is not known");
        });
        let status = Status::read(&mut Reader::new(w.as_bytes())).unwrap();
        assert_eq!(status.command, 0xA3);
        match status.into_result() {
            Err(TraciError::Command {
                command,
                description,
            }) => {
                assert_eq!(command, 0xA3);
                assert_eq!(description, "Lane 'nope' is not known");
            }
            other => panic!("{other:?}"),
        }

        let not_impl = [7, 0x42, 0x01, 0, 0, 0, 0];
        let err = Status::read(&mut Reader::new(&not_impl))
            .unwrap()
            .into_result()
            .unwrap_err();
        assert!(matches!(err, TraciError::Command { command: 0x42, .. }));

        let weird = [7, 0x42, 0x05, 0, 0, 0, 0];
        let err = Status::read(&mut Reader::new(&weird))
            .unwrap()
            .into_result()
            .unwrap_err();
        assert!(matches!(err, TraciError::Protocol(_)));

        for cut in 0..ok.len() {
            assert!(matches!(
                Status::read(&mut Reader::new(&ok[..cut])),
                Err(TraciError::Protocol(_))
            ));
        }
    }
}
