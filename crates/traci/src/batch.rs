//! Several commands in one message, and the client-side guards applied to every command.

use std::collections::HashSet;
use std::sync::Arc;

use crate::codec::{Reader, Status, Value, Writer};
use crate::constants::*;
use crate::error::{Result, TraciError};
use crate::subscription::SubscriptionResult;

/// Longest id (bytes) the client sends unless the batch knows it exists. SUMO aborts when an
/// error description exceeds 248 bytes (it writes the status length as a u8, trap 1); its
/// descriptions quote ids, and an id SUMO does not know is the usual cause of an error, so an
/// unknown id is kept well below that. Longer ids (netconvert and OSM nets have them) go out
/// when the batch was built with the ids known to exist in SUMO's network
/// ([`Batch::with_known_ids`]): SUMO answers those without an error.
pub const MAX_ID_LEN: usize = 64;

/// Characters accepted in a red/yellow/green state string.
pub const TLS_STATE_CHARS: &str = "GgruYyoOs";

/// The answer to one command of a [`Batch`].
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// A command answered by a status only (set, setOrder, close, unsubscribe), or a context
    /// subscription (whose results come with each step).
    Ok,
    /// The answer to getVersion.
    Version {
        /// TraCI API version (22 for SUMO 1.28).
        api: i32,
        /// Software name, e.g. "SUMO 1.28.0".
        software: String,
    },
    /// The value of a get.
    Value(Value),
    /// The immediate response to a subscribe.
    Subscribed(SubscriptionResult),
    /// A simulation step was made; its subscription results are in
    /// [`Connection::subscription_results`](crate::Connection::subscription_results).
    Stepped,
}

/// What a command expects after an OK status.
#[derive(Debug, Clone)]
pub(crate) enum Expect {
    Status(u8),
    Version,
    Value { cmd: u8, var: u8, id: String },
    Subscription { cmd: u8, id: String },
    Context { cmd: u8, id: String },
    Step,
}

impl Expect {
    fn command(&self) -> u8 {
        match self {
            Expect::Status(cmd) => *cmd,
            Expect::Version => CMD_GETVERSION,
            Expect::Value { cmd, .. }
            | Expect::Subscription { cmd, .. }
            | Expect::Context { cmd, .. } => *cmd,
            Expect::Step => CMD_SIMSTEP,
        }
    }
}

/// Several commands sent in one message; replies come back in the same order.
///
/// The simulation step, if any, is always sent **last** whatever the order of the calls
/// (SUMO runs every other command of a message before stepping, trap 3), so its reply is the
/// last one. When the step's target lies more than one simulation step ahead, the batch goes
/// out as two messages (commands, then the step), because SUMO 1.28 drops the other replies
/// of such a message. Guards are checked while building; the first refusal is reported by
/// [`Connection::send_batch`](crate::Connection::send_batch) and nothing is sent.
///
/// ```no_run
/// # fn demo(conn: &mut greentime_traci::Connection) -> greentime_traci::Result<()> {
/// use greentime_traci::{Batch, Value};
/// let mut batch = Batch::new();
/// batch
///     .get(0xA3, 0x14, "W2C_0", &[])
///     .set(0xC2, 0x20, "C", &Value::from("rrrGGGrrrrGGGr"))
///     .step(0.0);
/// let replies = conn.send_batch(&batch)?; // [Value(Int(..)), Ok, Stepped]
/// # Ok(()) }
/// ```
#[derive(Debug, Clone, Default)]
pub struct Batch {
    commands: Writer,
    expects: Vec<Expect>,
    step: Option<f64>,
    refused: Option<String>,
    known: Option<Arc<HashSet<String>>>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty batch that sends ids of any length found in `known` (the ids of the objects
    /// SUMO loaded: lanes, edges, traffic lights, detectors).
    pub fn with_known_ids(known: Arc<HashSet<String>>) -> Self {
        Batch {
            known: Some(known),
            ..Self::default()
        }
    }

    /// The id guard: short ids, or ids SUMO is known to have.
    fn check_id(&self, id: &str) -> Result<(), String> {
        if self.known.as_ref().is_some_and(|k| k.contains(id)) {
            return Ok(());
        }
        check_id(id)
    }

    /// Number of commands, the step included.
    pub fn len(&self) -> usize {
        self.expects.len() + usize::from(self.step.is_some())
    }

    /// True if the batch holds no command.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The target time of the step, if the batch has one.
    pub fn step_target(&self) -> Option<f64> {
        self.step
    }

    fn refuse(&mut self, why: String) -> &mut Self {
        self.refused.get_or_insert(why);
        self
    }

    /// Adds a get: `var`, `id` and optional typed `params` (SUMO expects at most one; wrap
    /// several in a [`Value::Compound`]). `domain_get_cmd` is 0xA0..=0xAF.
    pub fn get(&mut self, domain_get_cmd: u8, var: u8, id: &str, params: &[Value]) -> &mut Self {
        if !(0xA0..=0xAF).contains(&domain_get_cmd) {
            return self.refuse(format!(
                "0x{domain_get_cmd:02X} is not a get command (0xA0..=0xAF)"
            ));
        }
        if let Err(why) = self
            .check_id(id)
            .and_then(|_| params.iter().try_for_each(check_value))
        {
            return self.refuse(why);
        }
        self.commands.command(domain_get_cmd, |w| {
            w.ubyte(var).string(id);
            for p in params {
                w.value(p);
            }
        });
        self.expects.push(Expect::Value {
            cmd: domain_get_cmd,
            var,
            id: id.to_owned(),
        });
        self
    }

    /// Adds a set of `var` of `id` to `value`. `domain_set_cmd` is 0xC0..=0xCF.
    ///
    /// Only the alphabet of a traffic-light state is checked here; use
    /// [`Connection::set_red_yellow_green_state`](crate::Connection::set_red_yellow_green_state)
    /// to also check its length (SUMO aborts on a length mismatch).
    pub fn set(&mut self, domain_set_cmd: u8, var: u8, id: &str, value: &Value) -> &mut Self {
        if !(0xC0..=0xCF).contains(&domain_set_cmd) {
            return self.refuse(format!(
                "0x{domain_set_cmd:02X} is not a set command (0xC0..=0xCF)"
            ));
        }
        let checked = if domain_set_cmd == CMD_SET_TL_VARIABLE && var == TL_RED_YELLOW_GREEN_STATE {
            match value {
                Value::String(state) => check_tls_state(state),
                other => Err(format!(
                    "a traffic-light state must be a string, not a {}",
                    other.type_name()
                )),
            }
        } else {
            check_value(value)
        };
        if let Err(why) = self.check_id(id).and(checked) {
            return self.refuse(why);
        }
        self.commands.command(domain_set_cmd, |w| {
            w.ubyte(var).string(id).value(value);
        });
        self.expects.push(Expect::Status(domain_set_cmd));
        self
    }

    /// Adds a variable subscription of `vars` of `id` from `begin` to `end` (seconds;
    /// [`INVALID_DOUBLE_VALUE`] for both means "now … forever"). `domain_sub_cmd` is
    /// 0xD0..=0xDF; `vars` must hold 1..=255 variables.
    pub fn subscribe(
        &mut self,
        domain_sub_cmd: u8,
        id: &str,
        vars: &[u8],
        begin: f64,
        end: f64,
    ) -> &mut Self {
        if vars.is_empty() {
            return self.refuse("a subscription needs at least one variable".into());
        }
        self.subscription_command(domain_sub_cmd, id, vars, begin, end, true)
    }

    /// Adds a context subscription: `vars` of every object of `domain` (a get command such as
    /// [`CMD_GET_VEHICLE_VARIABLE`]) within `range_m` of `id`, from `begin` to `end` (as for
    /// [`Batch::subscribe`]). `domain_context_cmd` is 0x80..=0x8F. Its reply is
    /// [`Reply::Ok`]; after each step the results hold one entry per object in range (see
    /// [`SubscriptionResult::read_into`]).
    #[allow(clippy::too_many_arguments)]
    pub fn subscribe_context(
        &mut self,
        domain_context_cmd: u8,
        id: &str,
        domain: u8,
        range_m: f64,
        vars: &[u8],
        begin: f64,
        end: f64,
    ) -> &mut Self {
        let cmd = domain_context_cmd;
        if !(0x80..=0x8F).contains(&cmd) {
            return self.refuse(format!(
                "0x{cmd:02X} is not a context subscription command (0x80..=0x8F)"
            ));
        }
        let n = match u8::try_from(vars.len()) {
            Ok(n) if n > 0 => n,
            _ => {
                return self.refuse(format!(
                    "{} variables in one context subscription (1..=255)",
                    vars.len()
                ));
            }
        };
        if !range_m.is_finite() || range_m < 0.0 {
            return self.refuse(format!("invalid context range {range_m}"));
        }
        if let Err(why) = self.check_id(id) {
            return self.refuse(why);
        }
        self.commands.command(cmd, |w| {
            w.double(begin)
                .double(end)
                .string(id)
                .ubyte(domain)
                .double(range_m)
                .ubyte(n)
                .raw(vars);
        });
        self.expects.push(Expect::Context {
            cmd,
            id: id.to_owned(),
        });
        self
    }

    /// Adds a command cancelling the variable subscription of `id` in `domain_sub_cmd`.
    pub fn unsubscribe(&mut self, domain_sub_cmd: u8, id: &str) -> &mut Self {
        self.subscription_command(
            domain_sub_cmd,
            id,
            &[],
            INVALID_DOUBLE_VALUE,
            INVALID_DOUBLE_VALUE,
            false,
        )
    }

    fn subscription_command(
        &mut self,
        cmd: u8,
        id: &str,
        vars: &[u8],
        begin: f64,
        end: f64,
        expect_response: bool,
    ) -> &mut Self {
        if !(0xD0..=0xDF).contains(&cmd) {
            return self.refuse(format!(
                "0x{cmd:02X} is not a variable subscription command (0xD0..=0xDF)"
            ));
        }
        let Ok(n) = u8::try_from(vars.len()) else {
            return self.refuse(format!(
                "{} variables in one subscription (max 255)",
                vars.len()
            ));
        };
        if let Err(why) = self.check_id(id) {
            return self.refuse(why);
        }
        self.commands.command(cmd, |w| {
            w.double(begin).double(end).string(id).ubyte(n).raw(vars);
        });
        self.expects.push(if expect_response {
            Expect::Subscription {
                cmd,
                id: id.to_owned(),
            }
        } else {
            Expect::Status(cmd)
        });
        self
    }

    /// Adds the simulation step to `target_time` (0.0 = one step); it is sent last.
    /// The [`Connection`](crate::Connection) refuses targets that are not in the future.
    pub fn step(&mut self, target_time: f64) -> &mut Self {
        if self.step.is_some() {
            return self.refuse("a batch can hold only one simulation step".into());
        }
        if !target_time.is_finite() || target_time < 0.0 {
            return self.refuse(format!("invalid step target time {target_time}"));
        }
        self.step = Some(target_time);
        self
    }

    /// A copy of this batch without its step.
    pub(crate) fn without_step(&self) -> Batch {
        Batch {
            step: None,
            ..self.clone()
        }
    }

    pub(crate) fn version(&mut self) -> &mut Self {
        self.commands.command(CMD_GETVERSION, |_| {});
        self.expects.push(Expect::Version);
        self
    }

    pub(crate) fn status_command(&mut self, cmd: u8, body: &[u8]) -> &mut Self {
        self.commands.command_bytes(cmd, body);
        self.expects.push(Expect::Status(cmd));
        self
    }

    /// The refusal recorded while building, if any.
    pub(crate) fn refusal(&self) -> Option<&str> {
        self.refused.as_deref()
    }

    /// The whole message (length prefix, commands, the step last) and what each reply holds.
    pub(crate) fn encode(&self) -> (Vec<u8>, Vec<Expect>) {
        let mut w = Writer::new();
        w.int(0).raw(self.commands.as_bytes());
        let mut expects = self.expects.clone();
        if let Some(t) = self.step {
            w.command(CMD_SIMSTEP, |w| {
                w.double(t);
            });
            expects.push(Expect::Step);
        }
        let mut bytes = w.into_bytes();
        let total = i32::try_from(bytes.len()).unwrap_or(i32::MAX);
        bytes[..4].copy_from_slice(&total.to_be_bytes());
        (bytes, expects)
    }
}

/// Parsed replies of one message, plus the subscription results of its step, if any.
pub(crate) struct Replies {
    pub replies: Vec<Result<Reply>>,
    pub step_results: Option<Vec<SubscriptionResult>>,
}

/// Parses the body of SUMO's reply message against what each command expects.
///
/// A command answered with an error status gives an `Err` entry and parsing goes on; a
/// malformed message fails as a whole.
pub(crate) fn parse_replies(body: &[u8], expects: &[Expect]) -> Result<Replies> {
    let mut r = Reader::new(body);
    let mut replies = Vec::with_capacity(expects.len());
    let mut step_results = None;
    for expect in expects {
        let status = Status::read(&mut r)?;
        if status.command != expect.command() {
            return Err(TraciError::protocol(format!(
                "status for command 0x{:02X} where 0x{:02X} was expected",
                status.command,
                expect.command()
            )));
        }
        if let Err(err) = status.into_result() {
            // A failed subscription is still followed by a response carrying the error.
            let response_follows = matches!(expect, Expect::Subscription { cmd, .. }
                | Expect::Context { cmd, .. }
                if r.peek_command_id() == Some(cmd.wrapping_add(RESPONSE_OFFSET)));
            if response_follows {
                r.command()?;
            }
            replies.push(Err(err));
            continue;
        }
        let reply = match expect {
            Expect::Status(_) => Reply::Ok,
            Expect::Version => {
                let (id, mut b) = r.command()?;
                expect_id(id, CMD_GETVERSION)?;
                Reply::Version {
                    api: b.int()?,
                    software: b.string()?,
                }
            }
            Expect::Value { cmd, var, id } => {
                let (rid, mut b) = r.command()?;
                expect_id(rid, cmd.wrapping_add(RESPONSE_OFFSET))?;
                let (rvar, rname) = (b.ubyte()?, b.string()?);
                if rvar != *var || rname != *id {
                    return Err(TraciError::protocol(format!(
                        "response for variable 0x{rvar:02X} of '{rname}' where 0x{var:02X} of '{id}' was expected"
                    )));
                }
                Reply::Value(b.value()?)
            }
            Expect::Subscription { cmd, id } => {
                let sub = SubscriptionResult::read(&mut r)?;
                if !sub.is(*cmd, id) {
                    return Err(TraciError::protocol(format!(
                        "subscription response 0x{:02X} '{}' where 0x{:02X} '{id}' was expected",
                        sub.domain_response,
                        sub.id,
                        cmd.wrapping_add(RESPONSE_OFFSET)
                    )));
                }
                Reply::Subscribed(sub)
            }
            Expect::Context { cmd, id } => {
                let want = cmd.wrapping_add(RESPONSE_OFFSET);
                let (got, ego) = SubscriptionResult::read_into(&mut r, &mut Vec::new())?;
                if got != want || ego != *id {
                    return Err(TraciError::protocol(format!(
                        "context subscription response 0x{got:02X} '{ego}' where 0x{want:02X} '{id}' was expected"
                    )));
                }
                Reply::Ok
            }
            Expect::Step => {
                let n = r.int()?;
                let n = usize::try_from(n).map_err(|_| {
                    TraciError::protocol(format!("negative subscription count {n}"))
                })?;
                // Each response takes at least 11 bytes (long header, empty id, count).
                let mut results = Vec::with_capacity(n.min(r.remaining() / 11));
                for _ in 0..n {
                    SubscriptionResult::read_into(&mut r, &mut results)?;
                }
                step_results = Some(results);
                Reply::Stepped
            }
        };
        replies.push(Ok(reply));
    }
    if !r.is_empty() {
        return Err(TraciError::protocol(format!(
            "{} unexpected bytes after the last reply",
            r.remaining()
        )));
    }
    Ok(Replies {
        replies,
        step_results,
    })
}

fn expect_id(got: u8, want: u8) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(TraciError::protocol(format!(
            "response id 0x{got:02X} where 0x{want:02X} was expected"
        )))
    }
}

/// Trap 1: SUMO quotes ids in error descriptions and aborts if one exceeds 248 bytes.
pub(crate) fn check_id(id: &str) -> Result<(), String> {
    if id.len() > MAX_ID_LEN {
        let prefix: String = id.chars().take(20).collect();
        return Err(format!(
            "id '{prefix}…' is {} bytes; ids over {MAX_ID_LEN} bytes are refused because SUMO \
             aborts when an error message exceeds 248 bytes",
            id.len()
        ));
    }
    Ok(())
}

/// Applies the id length limit to every string inside a parameter or value.
fn check_value(v: &Value) -> Result<(), String> {
    match v {
        Value::String(s) => check_id(s),
        Value::StringList(list) => list.iter().try_for_each(|s| check_id(s)),
        Value::Compound(items) => items.iter().try_for_each(check_value),
        _ => Ok(()),
    }
}

/// A state string may be long (one letter per signal) but only holds state letters, which
/// SUMO never quotes in error messages.
pub(crate) fn check_tls_state(state: &str) -> Result<(), String> {
    match state.chars().find(|c| !TLS_STATE_CHARS.contains(*c)) {
        Some(bad) => Err(format!(
            "invalid character {bad:?} in traffic-light state (allowed: {TLS_STATE_CHARS})"
        )),
        None if state.is_empty() => Err("empty traffic-light state".into()),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_is_encoded_last() {
        let mut b = Batch::new();
        b.step(5.0)
            .get(CMD_GET_LANE_VARIABLE, 0x14, "W2C_0", &[])
            .set(CMD_SET_TL_VARIABLE, 0x20, "C", &Value::from("GGrr"));
        assert_eq!(b.len(), 3);
        let (msg, expects) = b.encode();
        let mut r = Reader::new(&msg);
        let mut body = r.message().unwrap();
        let ids: Vec<u8> = std::iter::from_fn(|| body.command().ok().map(|(id, _)| id)).collect();
        assert_eq!(ids, [0xA3, 0xC2, 0x02]);
        assert!(matches!(expects.last(), Some(Expect::Step)));
        assert!(b.refusal().is_none());
    }

    #[test]
    fn guards() {
        let long = "x".repeat(MAX_ID_LEN + 1);
        let ok = "x".repeat(MAX_ID_LEN);
        assert!(Batch::new().get(0xA3, 0x14, &ok, &[]).refusal().is_none());
        assert!(Batch::new().get(0xA3, 0x14, &long, &[]).refusal().is_some());
        // an id of any length goes out when SUMO is known to have it
        let known = Arc::new(HashSet::from([long.clone()]));
        let mut b = Batch::with_known_ids(known.clone());
        assert!(b.get(0xA3, 0x14, &long, &[]).refusal().is_none());
        let other = "y".repeat(MAX_ID_LEN + 1);
        assert!(
            Batch::with_known_ids(known)
                .get(0xA3, 0x14, &other, &[])
                .refusal()
                .is_some()
        );
        assert!(
            Batch::new()
                .get(
                    0xA4,
                    0x7E,
                    "v",
                    &[Value::Compound(vec![Value::String(long.clone())])]
                )
                .refusal()
                .is_some()
        );
        assert!(
            Batch::new()
                .set(0xC4, 0x40, &long, &Value::Double(1.0))
                .refusal()
                .is_some()
        );
        assert!(Batch::new().get(0x02, 0x14, "a", &[]).refusal().is_some());
        assert!(
            Batch::new()
                .set(0xA2, 0x20, "C", &Value::from("G"))
                .refusal()
                .is_some()
        );
        assert!(
            Batch::new()
                .subscribe(0xD3, "a", &[], 0.0, 1.0)
                .refusal()
                .is_some()
        );
        assert!(
            Batch::new()
                .subscribe(0x83, "a", &[0x14], 0.0, 1.0)
                .refusal()
                .is_some()
        );
        assert!(Batch::new().step(f64::NAN).refusal().is_some());
        assert!(Batch::new().step(1.0).step(2.0).refusal().is_some());
        // A long traffic-light state is fine; a wrong letter is not.
        let state = "Gr".repeat(100);
        assert!(
            Batch::new()
                .set(0xC2, 0x20, "C", &Value::from(state))
                .refusal()
                .is_none()
        );
        assert!(
            Batch::new()
                .set(0xC2, 0x20, "C", &Value::from("Gx"))
                .refusal()
                .is_some()
        );
        assert!(
            Batch::new()
                .set(0xC2, 0x20, "C", &Value::Int(3))
                .refusal()
                .is_some()
        );
    }
}
