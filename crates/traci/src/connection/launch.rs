//! Connecting to a freshly launched SUMO.

use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::process::Child;
use std::thread;
use std::time::{Duration, Instant};

use super::Connection;
use crate::error::{Result, TraciError};

/// Pause between connection attempts in [`connect_with_retry`].
pub const RETRY_INTERVAL: Duration = Duration::from_millis(25);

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
            // With nothing listening yet, a loopback connect can be handed the target port as
            // its own source port and open to itself (TCP simultaneous open): drop it and retry.
            Ok(stream) if is_self_connected(&stream) => {
                drop(stream);
                thread::sleep(RETRY_INTERVAL.min(left))
            }
            Ok(stream) => return Connection::from_stream(stream),
            Err(e) if is_retryable(&e) => thread::sleep(RETRY_INTERVAL.min(left)),
            Err(e) => return Err(TraciError::Io(e)),
        }
    }
}

fn is_self_connected(stream: &TcpStream) -> bool {
    matches!((stream.local_addr(), stream.peer_addr()), (Ok(a), Ok(b)) if a == b)
}

fn is_retryable(e: &io::Error) -> bool {
    use io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionReset | ConnectionAborted | TimedOut | WouldBlock
    )
}
