//! Encoding: values, commands (short and long form) and messages.

use super::Value;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Reader;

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
}
