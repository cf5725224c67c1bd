//! A TraCI connection to one SUMO process.

use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::process::Child;
use std::thread;
use std::time::{Duration, Instant};

use crate::batch::{Batch, Expect, Reply, check_tls_state, parse_replies};
use crate::codec::Value;
use crate::constants::*;
use crate::error::{Result, TraciError};
use crate::subscription::SubscriptionResult;

/// Default time to wait for any reply.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(60);

/// Largest reply message accepted (a corrupt length must not allocate gigabytes).
pub const MAX_MESSAGE_LEN: usize = 64 << 20;

/// Pause between connection attempts in [`connect_with_retry`].
pub const RETRY_INTERVAL: Duration = Duration::from_millis(25);

/// SUMO's time conversion (`TIME2STEPS`): seconds to integer milliseconds.
fn to_ms(t: f64) -> i64 {
    (t * 1000.0).round() as i64
}

/// The simulation clock as the client knows it, in SUMO's integer milliseconds.
#[derive(Debug, Clone, Copy)]
struct Clock {
    time_ms: i64,
    delta_ms: i64,
}

impl Clock {
    /// The time after `simulationStep(target)` from `self.time_ms`: SUMO steps while its time
    /// is below the target (one step for 0.0).
    fn after_step(self, target: f64) -> i64 {
        if target == 0.0 {
            return self.time_ms + self.delta_ms;
        }
        let ahead = (to_ms(target) - self.time_ms).max(0);
        let steps = (ahead + self.delta_ms - 1) / self.delta_ms;
        self.time_ms + steps * self.delta_ms
    }
}

/// A TraCI client connection over TCP.
///
/// Commands are answered one message at a time. A command error (SUMO's 0xFF status)
/// leaves the connection usable; a transport error (closed, timeout, I/O) makes every later
/// call fail with [`TraciError::Refused`].
/// A batch sent with [`Connection::send`] whose replies have not been read yet.
#[derive(Debug)]
#[must_use = "its replies must be read with Connection::receive"]
pub struct InFlight {
    expects: Vec<Expect>,
    stepped: bool,
}

impl InFlight {
    /// Whether the batch advances the simulation.
    pub fn is_step(&self) -> bool {
        self.stepped
    }
}

#[derive(Debug)]
pub struct Connection {
    stream: TcpStream,
    timeout: Duration,
    inbuf: Vec<u8>,
    clock: Option<Clock>,
    subscriptions: Vec<SubscriptionResult>,
    tls_state_len: HashMap<String, usize>,
    broken: Option<String>,
}

impl Connection {
    /// Connects once to a SUMO listening on `addr` (see [`connect_with_retry`] for a freshly
    /// launched SUMO).
    pub fn connect(addr: impl ToSocketAddrs) -> Result<Self> {
        Self::from_stream(TcpStream::connect(addr)?)
    }

    /// Wraps a connected stream: sets TCP_NODELAY and the [`DEFAULT_TIMEOUT`].
    pub fn from_stream(stream: TcpStream) -> Result<Self> {
        stream.set_nodelay(true)?;
        let mut conn = Connection {
            stream,
            timeout: DEFAULT_TIMEOUT,
            inbuf: Vec::new(),
            clock: None,
            subscriptions: Vec::new(),
            tls_state_len: HashMap::new(),
            broken: None,
        };
        conn.set_timeout(DEFAULT_TIMEOUT)?;
        Ok(conn)
    }

    /// Sets how long every read (and write) may wait before failing with
    /// [`TraciError::Timeout`]; `Duration::ZERO` waits forever.
    pub fn set_timeout(&mut self, timeout: Duration) -> Result<()> {
        let t = (!timeout.is_zero()).then_some(timeout);
        self.stream.set_read_timeout(t)?;
        self.stream.set_write_timeout(t)?;
        self.timeout = timeout;
        Ok(())
    }

    /// The current read/write timeout.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// The simulation time (s) as tracked by the client; `None` before the first step or
    /// [`simulation_time`](Self::simulation_time) call.
    pub fn time(&self) -> Option<f64> {
        self.clock.map(|c| c.time_ms as f64 / 1000.0)
    }

    // ---- control ----

    /// getVersion: `(API version, software)`, e.g. `(22, "SUMO 1.28.0")`.
    pub fn get_version(&mut self) -> Result<(i32, String)> {
        match self.one(Batch::new().version())? {
            Reply::Version { api, software } => Ok((api, software)),
            other => Err(unexpected(&other)),
        }
    }

    /// simulationStep to `target_time` (s; 0.0 = one step). Returns the subscription results
    /// SUMO sent after the step (also kept, see [`subscription`](Self::subscription)).
    ///
    /// Refuses a target that is not after the current time (trap 2: SUMO would move its
    /// target into the past and ignore later one-step calls).
    pub fn simulation_step(&mut self, target_time: f64) -> Result<&[SubscriptionResult]> {
        self.one(Batch::new().step(target_time))?;
        Ok(&self.subscriptions)
    }

    /// setOrder: this client's position among `--num-clients` clients.
    pub fn set_order(&mut self, order: i32) -> Result<()> {
        self.one(Batch::new().status_command(CMD_SETORDER, &order.to_be_bytes()))
            .map(drop)
    }

    /// close: SUMO answers, flushes its outputs and exits (wait for the process afterwards).
    pub fn close(mut self) -> Result<()> {
        self.one(Batch::new().status_command(CMD_CLOSE, &[]))?;
        // The peer may already be gone; there is nothing left to read.
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
        Ok(())
    }

    // ---- generic get / set / subscribe ----

    /// Gets variable `var` of object `id` with a domain get command (0xA0..=0xAF) and
    /// optional typed parameters.
    pub fn get(
        &mut self,
        domain_get_cmd: u8,
        var: u8,
        id: &str,
        params: &[Value],
    ) -> Result<Value> {
        match self.one(Batch::new().get(domain_get_cmd, var, id, params))? {
            Reply::Value(v) => Ok(v),
            other => Err(unexpected(&other)),
        }
    }

    /// Sets variable `var` of object `id` with a domain set command (0xC0..=0xCF).
    pub fn set(&mut self, domain_set_cmd: u8, var: u8, id: &str, value: &Value) -> Result<()> {
        self.one(Batch::new().set(domain_set_cmd, var, id, value))
            .map(drop)
    }

    /// Subscribes `vars` of `id` (`domain_sub_cmd` 0xD0..=0xDF) from `begin` to `end` s
    /// ([`INVALID_DOUBLE_VALUE`] for both: now … forever) and returns SUMO's immediate
    /// response. From then on every step returns the values.
    pub fn subscribe(
        &mut self,
        domain_sub_cmd: u8,
        id: &str,
        vars: &[u8],
        begin: f64,
        end: f64,
    ) -> Result<SubscriptionResult> {
        match self.one(Batch::new().subscribe(domain_sub_cmd, id, vars, begin, end))? {
            Reply::Subscribed(sub) => Ok(sub),
            other => Err(unexpected(&other)),
        }
    }

    /// Cancels the variable subscription of `id` in `domain_sub_cmd`.
    pub fn unsubscribe(&mut self, domain_sub_cmd: u8, id: &str) -> Result<()> {
        self.one(Batch::new().unsubscribe(domain_sub_cmd, id))?;
        self.subscriptions.retain(|s| !s.is(domain_sub_cmd, id));
        Ok(())
    }

    /// The latest results of all subscriptions, in the order SUMO sent them after the last
    /// step (subscriptions made since then are appended).
    pub fn subscription_results(&self) -> &[SubscriptionResult] {
        &self.subscriptions
    }

    /// The latest result of the subscription of `id` in `domain` (the subscribe command,
    /// e.g. 0xD3, or its response id 0xE3).
    pub fn subscription(&self, domain: u8, id: &str) -> Option<&SubscriptionResult> {
        self.subscriptions.iter().find(|s| s.is(domain, id))
    }

    // ---- batches ----

    /// Sends all commands of `batch` in one message (the step last) and returns one reply per
    /// command in order, the step's last. A command that SUMO answers with an error gives an
    /// `Err` entry; the outer error is for refusals, transport and protocol failures.
    pub fn send_batch(&mut self, batch: &Batch) -> Result<Vec<Result<Reply>>> {
        if let Some(why) = &self.broken {
            return Err(TraciError::Refused(format!(
                "the connection is unusable after an earlier error: {why}"
            )));
        }
        if let Some(why) = batch.refusal() {
            return Err(TraciError::Refused(why.to_owned()));
        }
        let Some(target) = batch.step_target() else {
            return self.exchange(batch);
        };
        let clock = self.clock()?;
        if target != 0.0 && to_ms(target) <= clock.time_ms {
            return Err(TraciError::Refused(format!(
                "simulation step to {target} s is not after the current time {} s; SUMO \
                 would stop advancing on later one-step calls (use 0.0 for one step)",
                clock.time_ms as f64 / 1000.0
            )));
        }
        let after_step = clock.after_step(target);
        let replies = if after_step - clock.time_ms > clock.delta_ms && batch.len() > 1 {
            // SUMO 1.28 drops the replies of a message whose step spans several simulation
            // steps: send the other commands first (they run before the step anyway).
            let mut replies = self.exchange(&batch.without_step())?;
            replies.extend(self.exchange(Batch::new().step(target))?);
            replies
        } else {
            self.exchange(batch)?
        };
        let stepped = matches!(replies.last(), Some(Ok(Reply::Stepped)));
        // A subscribed simulation time is authoritative.
        let sim_time = self
            .subscription(CMD_SUBSCRIBE_SIM_VARIABLE, "")
            .and_then(|s| s.f64(VAR_TIME));
        self.clock = match (stepped, sim_time) {
            (true, Some(t)) => Some(Clock {
                time_ms: to_ms(t),
                ..clock
            }),
            (true, None) => Some(Clock {
                time_ms: after_step,
                ..clock
            }),
            // A failed step leaves the time unknown: ask again before the next one.
            (false, _) => None,
        };
        Ok(replies)
    }

    /// Sends `batch` without waiting for its reply, so that SUMO can start on it while the
    /// client is still reading earlier replies (pipelining: on a machine where a TCP round trip
    /// costs as much as a simulation step, this halves a run's time). Read the replies in the
    /// order sent with [`receive`](Self::receive). Only one-step batches (`step(0.0)`) or
    /// batches without a step can be pipelined.
    pub fn send(&mut self, batch: &Batch) -> Result<InFlight> {
        if let Some(why) = &self.broken {
            return Err(TraciError::Refused(format!(
                "the connection is unusable after an earlier error: {why}"
            )));
        }
        if let Some(why) = batch.refusal() {
            return Err(TraciError::Refused(why.to_owned()));
        }
        let stepped = match batch.step_target() {
            None => false,
            Some(0.0) => true,
            Some(t) => {
                return Err(TraciError::Refused(format!(
                    "a step to {t} s cannot be pipelined; only one-step batches (0.0) can"
                )));
            }
        };
        // no clock query here: it would be a round trip in the middle of the pipeline; a
        // one-step batch cannot hit trap 2, and the clock (if known) advances on receipt
        let (msg, expects) = batch.encode();
        self.transport(|conn| conn.write_message(&msg))?;
        Ok(InFlight { expects, stepped })
    }

    /// Reads the replies of a batch sent with [`send`](Self::send) (oldest first).
    pub fn receive(&mut self, in_flight: InFlight) -> Result<Vec<Result<Reply>>> {
        self.transport(Connection::read_message)?;
        let parsed = parse_replies(&self.inbuf, &in_flight.expects)?;
        for reply in &parsed.replies {
            if let Ok(Reply::Subscribed(sub)) = reply {
                self.remember(sub.clone());
            }
        }
        if let Some(results) = parsed.step_results {
            self.subscriptions = results;
        }
        if in_flight.stepped {
            let stepped = matches!(parsed.replies.last(), Some(Ok(Reply::Stepped)));
            self.clock = match self.clock {
                Some(c) if stepped => Some(Clock {
                    time_ms: c.time_ms + c.delta_ms,
                    ..c
                }),
                _ => None,
            };
        }
        Ok(parsed.replies)
    }

    /// One message out, one message back; keeps subscription results.
    fn exchange(&mut self, batch: &Batch) -> Result<Vec<Result<Reply>>> {
        let (msg, expects) = batch.encode();
        self.transport(|conn| conn.write_message(&msg))?;
        self.transport(Connection::read_message)?;
        let parsed = parse_replies(&self.inbuf, &expects)?;
        for reply in &parsed.replies {
            if let Ok(Reply::Subscribed(sub)) = reply {
                self.remember(sub.clone());
            }
        }
        if let Some(results) = parsed.step_results {
            self.subscriptions = results;
        }
        Ok(parsed.replies)
    }

    /// Sends a one-command batch and returns its single reply.
    fn one(&mut self, batch: &Batch) -> Result<Reply> {
        self.send_batch(batch)?
            .into_iter()
            .next()
            .unwrap_or_else(|| Err(TraciError::protocol("no reply")))
    }

    fn remember(&mut self, sub: SubscriptionResult) {
        match self
            .subscriptions
            .iter_mut()
            .find(|s| s.is(sub.domain_response, &sub.id))
        {
            Some(slot) => *slot = sub,
            None => self.subscriptions.push(sub),
        }
    }

    /// The clock, asking SUMO for its time and step length the first time (one round trip).
    fn clock(&mut self) -> Result<Clock> {
        if let Some(c) = self.clock {
            return Ok(c);
        }
        let mut b = Batch::new();
        b.get(CMD_GET_SIM_VARIABLE, VAR_DELTA_T, "", &[]).get(
            CMD_GET_SIM_VARIABLE,
            VAR_TIME,
            "",
            &[],
        );
        let mut replies = self.send_batch(&b)?.into_iter();
        let mut next_f64 = || match replies.next() {
            Some(Ok(Reply::Value(Value::Double(v)))) => Ok(v),
            Some(Err(e)) => Err(e),
            other => Err(TraciError::protocol(format!(
                "expected a double, got {other:?}"
            ))),
        };
        let (delta, time) = (next_f64()?, next_f64()?);
        let delta_ms = to_ms(delta);
        if delta_ms <= 0 {
            return Err(TraciError::protocol(format!("step length {delta} s")));
        }
        let clock = Clock {
            time_ms: to_ms(time),
            delta_ms,
        };
        self.clock = Some(clock);
        Ok(clock)
    }

    // ---- transport ----

    /// Runs a transport operation; a failure marks the connection broken.
    fn transport(&mut self, op: impl FnOnce(&mut Self) -> Result<()>) -> Result<()> {
        let result = op(self);
        if let Err(e) = &result {
            self.broken = Some(e.to_string());
        }
        result
    }

    fn io_error(&self, e: io::Error, doing: &str) -> TraciError {
        use io::ErrorKind::*;
        match e.kind() {
            WouldBlock | TimedOut => TraciError::Timeout(self.timeout),
            UnexpectedEof | ConnectionReset | ConnectionAborted | BrokenPipe | NotConnected => {
                TraciError::Closed(format!(
                    "SUMO closed the connection while {doing} ({e}); it has probably exited or \
                     crashed — see its output for the reason"
                ))
            }
            _ => TraciError::Io(e),
        }
    }

    fn write_message(&mut self, msg: &[u8]) -> Result<()> {
        self.stream
            .write_all(msg)
            .map_err(|e| self.io_error(e, "the client was sending a command"))
    }

    /// Reads one message body (after its i32 length) into `self.inbuf`.
    fn read_message(&mut self) -> Result<()> {
        let mut len = [0u8; 4];
        self.stream
            .read_exact(&mut len)
            .map_err(|e| self.io_error(e, "the client was waiting for a reply"))?;
        let len = i32::from_be_bytes(len);
        let body_len = usize::try_from(len)
            .ok()
            .and_then(|l| l.checked_sub(4))
            .filter(|&l| l <= MAX_MESSAGE_LEN)
            .ok_or_else(|| TraciError::protocol(format!("invalid message length {len}")))?;
        self.inbuf.resize(body_len, 0);
        self.stream
            .read_exact(&mut self.inbuf)
            .map_err(|e| self.io_error(e, "the client was reading a reply"))
    }

    // ---- typed helpers ----

    fn get_f64(&mut self, cmd: u8, var: u8, id: &str) -> Result<f64> {
        let v = self.get(cmd, var, id, &[])?;
        v.as_f64().ok_or_else(|| wrong_type("double", &v))
    }

    fn get_i32(&mut self, cmd: u8, var: u8, id: &str) -> Result<i32> {
        let v = self.get(cmd, var, id, &[])?;
        v.as_i32().ok_or_else(|| wrong_type("int", &v))
    }

    fn get_string(&mut self, cmd: u8, var: u8, id: &str) -> Result<String> {
        match self.get(cmd, var, id, &[])? {
            Value::String(s) => Ok(s),
            v => Err(wrong_type("string", &v)),
        }
    }

    fn get_string_list(&mut self, cmd: u8, var: u8, id: &str) -> Result<Vec<String>> {
        match self.get(cmd, var, id, &[])? {
            Value::StringList(l) => Ok(l),
            v => Err(wrong_type("stringlist", &v)),
        }
    }

    /// Current simulation time in s (0xAB/0x66); also updates the tracked clock.
    pub fn simulation_time(&mut self) -> Result<f64> {
        let t = self.get_f64(CMD_GET_SIM_VARIABLE, VAR_TIME, "")?;
        if let Some(clock) = self.clock.as_mut() {
            clock.time_ms = to_ms(t);
        }
        Ok(t)
    }

    /// Vehicles departed in the last step (0x73; per step, accumulate yourself).
    pub fn departed_number(&mut self) -> Result<i32> {
        self.get_i32(CMD_GET_SIM_VARIABLE, VAR_DEPARTED_VEHICLES_NUMBER, "")
    }

    /// Vehicles arrived in the last step (0x79; per step, accumulate yourself).
    pub fn arrived_number(&mut self) -> Result<i32> {
        self.get_i32(CMD_GET_SIM_VARIABLE, VAR_ARRIVED_VEHICLES_NUMBER, "")
    }

    /// Vehicles running or still to be inserted (0x7D).
    pub fn min_expected_number(&mut self) -> Result<i32> {
        self.get_i32(CMD_GET_SIM_VARIABLE, VAR_MIN_EXPECTED_VEHICLES, "")
    }

    /// Halting vehicles on a lane in the last step (0xA3/0x14).
    pub fn lane_halting_number(&mut self, lane: &str) -> Result<i32> {
        self.get_i32(
            CMD_GET_LANE_VARIABLE,
            LAST_STEP_VEHICLE_HALTING_NUMBER,
            lane,
        )
    }

    /// Summed waiting time of the vehicles on a lane, s (0xA3/0x7A).
    pub fn lane_waiting_time(&mut self, lane: &str) -> Result<f64> {
        self.get_f64(CMD_GET_LANE_VARIABLE, VAR_WAITING_TIME, lane)
    }

    /// Vehicles on a lane in the last step (0xA3/0x10).
    pub fn lane_vehicle_number(&mut self, lane: &str) -> Result<i32> {
        self.get_i32(CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_NUMBER, lane)
    }

    /// Ids of the vehicles on a lane in the last step (0xA3/0x12).
    pub fn lane_vehicle_ids(&mut self, lane: &str) -> Result<Vec<String>> {
        self.get_string_list(CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_ID_LIST, lane)
    }

    /// The red/yellow/green state of a traffic light (0xA2/0x20).
    pub fn red_yellow_green_state(&mut self, tls: &str) -> Result<String> {
        let state = self.get_string(CMD_GET_TL_VARIABLE, TL_RED_YELLOW_GREEN_STATE, tls)?;
        self.tls_state_len.insert(tls.to_owned(), state.len());
        Ok(state)
    }

    /// Sets the red/yellow/green state of a traffic light (0xC2/0x20; SUMO switches the light
    /// to its "online" program).
    ///
    /// Refuses a state whose length differs from the light's signal count (SUMO aborts on a
    /// mismatch); the count is read from SUMO once per light.
    pub fn set_red_yellow_green_state(&mut self, tls: &str, state: &str) -> Result<()> {
        check_tls_state(state).map_err(TraciError::Refused)?;
        let expected = match self.tls_state_len.get(tls) {
            Some(&n) => n,
            None => self.red_yellow_green_state(tls)?.len(),
        };
        if state.len() != expected {
            return Err(TraciError::Refused(format!(
                "state '{state}' has {} signals but traffic light '{tls}' has {expected}; SUMO \
                 aborts on a mismatch",
                state.len()
            )));
        }
        self.set(
            CMD_SET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            tls,
            &Value::String(state.to_owned()),
        )
    }

    /// The lanes controlled by a traffic light, one per signal index (0xA2/0x26).
    pub fn controlled_lanes(&mut self, tls: &str) -> Result<Vec<String>> {
        self.get_string_list(CMD_GET_TL_VARIABLE, TL_CONTROLLED_LANES, tls)
    }

    /// Ids of all vehicles in the network (0xA4/0x00).
    pub fn vehicle_ids(&mut self) -> Result<Vec<String>> {
        self.get_string_list(CMD_GET_VEHICLE_VARIABLE, ID_LIST, "")
    }

    /// Speed of a vehicle, m/s (0xA4/0x40).
    pub fn vehicle_speed(&mut self, vehicle: &str) -> Result<f64> {
        self.get_f64(CMD_GET_VEHICLE_VARIABLE, VAR_SPEED, vehicle)
    }
}

fn unexpected(reply: &Reply) -> TraciError {
    TraciError::protocol(format!("unexpected reply {reply:?}"))
}

fn wrong_type(want: &str, got: &Value) -> TraciError {
    TraciError::protocol(format!("expected a {want}, got a {}", got.type_name()))
}

/// A free TCP port on 127.0.0.1, for `sumo --remote-port` (bind to port 0, read it, release it).
pub fn free_port() -> Result<u16> {
    let listener = TcpListener::bind(("127.0.0.1", 0))?;
    Ok(listener.local_addr()?.port())
}

/// Connects to a freshly launched SUMO on 127.0.0.1:`port`, retrying every
/// [`RETRY_INTERVAL`] (SUMO listens only after loading its inputs) until `timeout`.
///
/// Fails with [`TraciError::Closed`] as soon as `child` has exited (e.g. the port was taken:
/// relaunch on a new port) and with [`TraciError::Timeout`] at the deadline. The child is not
/// killed on failure; that is up to the caller.
pub fn connect_with_retry(port: u16, child: &mut Child, timeout: Duration) -> Result<Connection> {
    let addr = SocketAddr::from(([127, 0, 0, 1], port));
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait()? {
            return Err(TraciError::Closed(format!(
                "SUMO exited ({status}) before accepting a TraCI connection on port {port}; \
                 see its output for the reason"
            )));
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(TraciError::Timeout(timeout));
        }
        match TcpStream::connect_timeout(&addr, left.min(Duration::from_secs(1))) {
            Ok(stream) => return Connection::from_stream(stream),
            Err(e) if is_retryable(&e) => thread::sleep(RETRY_INTERVAL.min(left)),
            Err(e) => return Err(TraciError::Io(e)),
        }
    }
}

fn is_retryable(e: &io::Error) -> bool {
    use io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionReset | ConnectionAborted | TimedOut | WouldBlock
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_follows_sumo_stepping() {
        let c = Clock {
            time_ms: 5000,
            delta_ms: 1000,
        };
        assert_eq!(c.after_step(0.0), 6000);
        assert_eq!(c.after_step(6.0), 6000);
        assert_eq!(c.after_step(5.5), 6000);
        assert_eq!(c.after_step(8.2), 9000);
        let c = Clock {
            time_ms: 0,
            delta_ms: 100,
        };
        assert_eq!(c.after_step(0.3), 300);
        assert_eq!(c.after_step(0.0), 100);
    }
}
