//! Variable subscription responses.

use crate::codec::{Reader, Value, Writer};
use crate::constants::{RESPONSE_OFFSET, RTYPE_ERR, RTYPE_OK, TYPE_STRING};
use crate::error::{Result, TraciError};

/// The values of one variable subscription, as SUMO sends them after a subscribe command and
/// after every simulation step.
#[derive(Debug, Clone, PartialEq)]
pub struct SubscriptionResult {
    /// Response id: the subscribe command + 0x10 (e.g. `0xE3` for lanes).
    pub domain_response: u8,
    /// The subscribed object (`""` for the simulation).
    pub id: String,
    /// `(variable, value)` in subscription order; `Err` holds SUMO's error text for a variable
    /// it could not retrieve.
    pub values: Vec<(u8, Result<Value, String>)>,
}

impl SubscriptionResult {
    /// Reads one response command:
    /// `u8 domain_response | string id | u8 n | n × (u8 var, u8 status, u8 type, value)`.
    pub fn read(r: &mut Reader<'_>) -> Result<Self> {
        let (domain_response, mut body) = r.command()?;
        let id = body.string()?;
        let n = body.ubyte()?;
        let mut values = Vec::with_capacity(usize::from(n));
        for _ in 0..n {
            let var = body.ubyte()?;
            let status = body.ubyte()?;
            let value = body.value()?;
            let entry = match status {
                RTYPE_OK => Ok(value),
                RTYPE_ERR => Err(match value {
                    Value::String(s) => s,
                    other => format!("{other:?}"),
                }),
                other => {
                    return Err(TraciError::protocol(format!(
                        "unknown status 0x{other:02X} for variable 0x{var:02X} of '{id}'"
                    )));
                }
            };
            values.push((var, entry));
        }
        if !body.is_empty() {
            return Err(TraciError::protocol(format!(
                "{} trailing bytes in subscription response for '{id}'",
                body.remaining()
            )));
        }
        Ok(SubscriptionResult {
            domain_response,
            id,
            values,
        })
    }

    /// Writes this response in the long form, as SUMO does (used by tests and fake servers).
    pub fn write(&self, w: &mut Writer) {
        let mut body = Writer::new();
        body.string(&self.id);
        body.ubyte(u8::try_from(self.values.len()).unwrap_or(u8::MAX));
        for (var, value) in self.values.iter().take(usize::from(u8::MAX)) {
            body.ubyte(*var);
            match value {
                Ok(v) => body.ubyte(RTYPE_OK).value(v),
                Err(e) => body.ubyte(RTYPE_ERR).ubyte(TYPE_STRING).string(e),
            };
        }
        w.command_long(self.domain_response, body.as_bytes());
    }

    /// True if this result belongs to `domain` (a subscribe command such as `0xD3`, or its
    /// response id `0xE3`) and object `id`.
    pub fn is(&self, domain: u8, id: &str) -> bool {
        (self.domain_response == domain
            || self.domain_response == domain.wrapping_add(RESPONSE_OFFSET))
            && self.id == id
    }

    /// The value or error of a variable.
    pub fn entry(&self, var: u8) -> Option<&Result<Value, String>> {
        self.values.iter().find(|(v, _)| *v == var).map(|(_, e)| e)
    }

    /// The value of a variable, if SUMO delivered it without error.
    pub fn get(&self, var: u8) -> Option<&Value> {
        self.entry(var).and_then(|e| e.as_ref().ok())
    }

    /// A double variable.
    pub fn f64(&self, var: u8) -> Option<f64> {
        self.get(var).and_then(Value::as_f64)
    }

    /// An integer variable.
    pub fn i32(&self, var: u8) -> Option<i32> {
        self.get(var).and_then(Value::as_i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes SUMO 1.28 sent for a subscription of lane W2C_0's halting number and waiting time.
    const LANE_SUB: [u8; 34] = [
        0x00, 0x00, 0x00, 0x00, 0x22, 0xE3, 0x00, 0x00, 0x00, 0x05, b'W', b'2', b'C', b'_', b'0',
        0x02, 0x14, 0x00, 0x09, 0x00, 0x00, 0x00, 0x00, 0x7A, 0x00, 0x0B, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00,
    ];

    #[test]
    fn parses_sumo_bytes_and_writes_them_back() {
        let sub = SubscriptionResult::read(&mut Reader::new(&LANE_SUB)).unwrap();
        assert_eq!(sub.domain_response, 0xE3);
        assert_eq!(sub.id, "W2C_0");
        assert_eq!(sub.i32(0x14), Some(0));
        assert_eq!(sub.f64(0x7A), Some(0.0));
        assert!(sub.is(0xD3, "W2C_0") && sub.is(0xE3, "W2C_0") && !sub.is(0xD2, "W2C_0"));
        let mut w = Writer::new();
        sub.write(&mut w);
        assert_eq!(w.as_bytes(), LANE_SUB);
        for cut in 0..LANE_SUB.len() {
            assert!(matches!(
                SubscriptionResult::read(&mut Reader::new(&LANE_SUB[..cut])),
                Err(TraciError::Protocol(_))
            ));
        }
    }

    #[test]
    fn variable_errors_are_kept() {
        let sub = SubscriptionResult {
            domain_response: 0xE3,
            id: "W2C_1".into(),
            values: vec![(0x99, Err("unsupported variable 0x99".into()))],
        };
        let mut w = Writer::new();
        sub.write(&mut w);
        let back = SubscriptionResult::read(&mut Reader::new(w.as_bytes())).unwrap();
        assert_eq!(back, sub);
        assert_eq!(back.get(0x99), None);
        assert!(back.entry(0x99).unwrap().is_err());
    }
}
