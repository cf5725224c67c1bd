//! A TraCI connection to one SUMO process.
//!
//! * this module: the [`Connection`] and its generic commands (get, set, subscribe, control);
//! * `exchange`: batches out, replies back, in lock-step or pipelined, with the client's
//!   guards and its simulation clock;
//! * `transport`: framing messages on the TCP stream and classifying its failures;
//! * `typed`: typed getters and the traffic-light state setter;
//! * `launch`: finding a port and connecting to a freshly started SUMO.

use std::collections::HashMap;
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use crate::batch::{Batch, Expect, Reply};
use crate::codec::Value;
use crate::constants::*;
use crate::error::{Result, TraciError};
use crate::subscription::SubscriptionResult;

mod exchange;
mod launch;
mod transport;
mod typed;

use exchange::Clock;
pub use launch::{RETRY_INTERVAL, connect_with_retry, free_port};

/// Default time to wait for any reply.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(60);

/// Largest reply message accepted (a corrupt length must not allocate gigabytes).
pub const MAX_MESSAGE_LEN: usize = 64 << 20;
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

/// A TraCI client connection over TCP.
///
/// Commands are answered one message at a time. A command error (SUMO's 0xFF status)
/// leaves the connection usable; a transport error (closed, timeout, I/O) makes every later
/// call fail with [`TraciError::Refused`].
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

    /// Sends a one-command batch and returns its single reply.
    fn one(&mut self, batch: &Batch) -> Result<Reply> {
        self.send_batch(batch)?
            .into_iter()
            .next()
            .unwrap_or_else(|| Err(TraciError::protocol("no reply")))
    }
}

fn unexpected(reply: &Reply) -> TraciError {
    TraciError::protocol(format!("unexpected reply {reply:?}"))
}
