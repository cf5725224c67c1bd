//! Batches out, replies back: in lock-step ([`Connection::send_batch`]) or pipelined
//! ([`Connection::send`] / [`Connection::receive`]), behind the client's guards (a broken
//! connection, the batch's own refusals, steps that are not into the future), keeping the
//! subscription results and the simulation clock.

use super::{Connection, InFlight};
use crate::batch::{Batch, Expect, Reply, parse_replies};
use crate::codec::Value;
use crate::constants::*;
use crate::error::{Result, TraciError};
use crate::subscription::SubscriptionResult;

/// SUMO's time conversion (`TIME2STEPS`): seconds to integer milliseconds.
pub(super) fn to_ms(t: f64) -> i64 {
    (t * 1000.0).round() as i64
}

/// The simulation clock as the client knows it, in SUMO's integer milliseconds.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    pub(super) time_ms: i64,
    pub(super) delta_ms: i64,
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

impl Connection {
    /// Refuses `batch` when the connection broke earlier or the batch itself is refused
    /// (see [`Batch`]'s guards); nothing is sent then.
    fn guard(&self, batch: &Batch) -> Result<()> {
        if let Some(why) = &self.broken {
            return Err(TraciError::Refused(format!(
                "the connection is unusable after an earlier error: {why}"
            )));
        }
        if let Some(why) = batch.refusal() {
            return Err(TraciError::Refused(why.to_owned()));
        }
        Ok(())
    }

    /// Sends all commands of `batch` in one message (the step last) and returns one reply per
    /// command in order, the step's last. A command that SUMO answers with an error gives an
    /// `Err` entry; the outer error is for refusals, transport and protocol failures.
    pub fn send_batch(&mut self, batch: &Batch) -> Result<Vec<Result<Reply>>> {
        self.guard(batch)?;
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
    /// client is still reading earlier replies (pipelining: SUMO need not wait a TCP round trip
    /// between steps). Read the replies in the order sent with [`receive`](Self::receive).
    /// Only one-step batches (`step(0.0)`) or batches without a step can be pipelined.
    pub fn send(&mut self, batch: &Batch) -> Result<InFlight> {
        self.guard(batch)?;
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
        let replies = self.parse(&in_flight.expects)?;
        if in_flight.stepped {
            let stepped = matches!(replies.last(), Some(Ok(Reply::Stepped)));
            self.clock = match self.clock {
                Some(c) if stepped => Some(Clock {
                    time_ms: c.time_ms + c.delta_ms,
                    ..c
                }),
                _ => None,
            };
        }
        Ok(replies)
    }

    /// One message out, one message back; keeps subscription results.
    fn exchange(&mut self, batch: &Batch) -> Result<Vec<Result<Reply>>> {
        let (msg, expects) = batch.encode();
        self.transport(|conn| conn.write_message(&msg))?;
        self.transport(Connection::read_message)?;
        self.parse(&expects)
    }

    /// Parses the message just read against what its commands expect, and keeps the
    /// subscription results among the replies.
    fn parse(&mut self, expects: &[Expect]) -> Result<Vec<Result<Reply>>> {
        let parsed = parse_replies(&self.inbuf, expects)?;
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
