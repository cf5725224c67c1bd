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
        let values = read_values(&mut body, n, &id)?;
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

    /// Reads one response command, a variable subscription's or a context subscription's
    /// (response ids 0x90..=0x9F: `u8 response | string ego | u8 domain | u8 n | i32 objects |
    /// objects × (string id, n × (u8 var, u8 status, u8 type, value))`), into `out`: a context
    /// gives one result per object in range, each with the context's response id and the
    /// object's id. Returns the response id and the subscribed (ego) object's id.
    pub fn read_into(r: &mut Reader<'_>, out: &mut Vec<Self>) -> Result<(u8, String)> {
        if !r.peek_command_id().is_some_and(is_context_response) {
            let sub = Self::read(r)?;
            let key = (sub.domain_response, sub.id.clone());
            out.push(sub);
            return Ok(key);
        }
        let (domain_response, mut body) = r.command()?;
        let ego = body.string()?;
        let _domain = body.ubyte()?;
        let n = body.ubyte()?;
        let objects = body.int()?;
        let objects = usize::try_from(objects)
            .map_err(|_| TraciError::protocol(format!("negative object count {objects}")))?;
        for _ in 0..objects {
            let id = body.string()?;
            let values = read_values(&mut body, n, &id)?;
            out.push(SubscriptionResult {
                domain_response,
                id,
                values,
            });
        }
        if !body.is_empty() {
            return Err(TraciError::protocol(format!(
                "{} trailing bytes in context subscription response for '{ego}'",
                body.remaining()
            )));
        }
        Ok((domain_response, ego))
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

/// Whether `id` is the response id of a context subscription (0x90..=0x9F).
pub fn is_context_response(id: u8) -> bool {
    (0x90..=0x9F).contains(&id)
}

/// `n` × (u8 var, u8 status, u8 type, value) of object `id`.
fn read_values(body: &mut Reader<'_>, n: u8, id: &str) -> Result<Vec<(u8, Result<Value, String>)>> {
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
    Ok(values)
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

    #[test]
    fn a_context_response_gives_one_result_per_object() {
        let mut body = Writer::new();
        body.string("C").ubyte(0xA4).ubyte(2).int(2);
        for (id, speed) in [("a.0", 3.5), ("b.1", 0.0)] {
            body.string(id);
            body.ubyte(0x40)
                .ubyte(RTYPE_OK)
                .value(&Value::Double(speed));
            body.ubyte(0x51)
                .ubyte(RTYPE_OK)
                .value(&Value::String("W2C_0".into()));
        }
        let mut w = Writer::new();
        w.command_long(0x99, body.as_bytes());
        let mut out = Vec::new();
        let key = SubscriptionResult::read_into(&mut Reader::new(w.as_bytes()), &mut out).unwrap();
        assert_eq!(key, (0x99, "C".to_string()));
        assert_eq!(out.len(), 2);
        assert_eq!((out[1].domain_response, out[1].id.as_str()), (0x99, "b.1"));
        assert_eq!(out[0].f64(0x40), Some(3.5));
        assert_eq!(out[1].get(0x51).and_then(Value::as_str), Some("W2C_0"));
        // a variable response reads as before
        let mut out = Vec::new();
        SubscriptionResult::read_into(&mut Reader::new(&LANE_SUB), &mut out).unwrap();
        assert_eq!(out[0].id, "W2C_0");
    }
}
