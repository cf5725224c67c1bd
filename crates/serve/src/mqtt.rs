//! The MQTT side: the embedded broker (rumqttd), broker addresses, the `serve` loop (a thin
//! async shell around [`Runtime`]: subscribe, hand each message over, publish the command;
//! reconnect with backoff when the broker is lost) and the field's blocking link.

use std::collections::HashMap;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use rumqttc::{Event, MqttOptions, Packet, QoS};

use crate::field::Link;
use crate::runtime::Runtime;
use crate::schema::{
    Command, FIELD_FILTER, MAX_PAYLOAD_BYTES, Outgoing, field_topic, signal_topic,
};

/// Where the broker is: `mqtt://host:port` (or `host:port`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BrokerUrl {
    /// Host name or address.
    pub host: String,
    /// TCP port.
    pub port: u16,
}

impl std::str::FromStr for BrokerUrl {
    type Err = String;
    fn from_str(s: &str) -> Result<BrokerUrl, String> {
        let rest = s.strip_prefix("mqtt://").unwrap_or(s);
        if rest.contains("://") {
            return Err(format!("`{s}`: only mqtt:// (plain TCP) is supported"));
        }
        let rest = rest.trim_end_matches('/');
        let (host, port) = rest
            .rsplit_once(':')
            .map_or((rest, Ok(1883)), |(h, p)| (h, p.parse::<u16>()));
        let port = port.map_err(|_| format!("`{s}`: the port is not a number"))?;
        if host.is_empty() {
            return Err(format!("`{s}`: no host"));
        }
        Ok(BrokerUrl {
            host: host
                .trim_start_matches('[')
                .trim_end_matches(']')
                .to_string(),
            port,
        })
    }
}

impl std::fmt::Display for BrokerUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "mqtt://{}:{}", self.host, self.port)
    }
}

/// A log sink (stderr in the command line).
pub type Log = Arc<dyn Fn(&str) + Send + Sync>;

/// The MQTT packet size the clients accept, bytes: above the schema's maximum so that an
/// oversized message reaches the envelope and is rejected there, with its reason.
const MAX_PACKET_BYTES: usize = 4 * MAX_PAYLOAD_BYTES;

/// `serve`'s own connection to the embedded broker: in process, so no TCP (and no Nagle
/// delay) between the router and the runtime.
pub struct LocalLink {
    /// Publishes and subscribes.
    pub tx: rumqttd::local::LinkTx,
    /// Receives what the subscriptions match.
    pub rx: rumqttd::local::LinkRx,
}

/// Starts the embedded broker on `listen` in threads of its own, waits until it accepts
/// connections, and returns `serve`'s in-process link to it.
pub fn start_embedded_broker(listen: SocketAddr) -> Result<LocalLink> {
    let mut links = start_embedded_broker_with(listen, &["greentime-serve"])?;
    Ok(links.remove(0))
}

/// As [`start_embedded_broker`], with one in-process link per client id (the bench's load
/// generator has one of its own).
pub fn start_embedded_broker_with(listen: SocketAddr, ids: &[&str]) -> Result<Vec<LocalLink>> {
    use rumqttd::{Config, ConnectionSettings, RouterConfig, ServerSettings};
    let server = ServerSettings {
        name: "v4".into(),
        listen,
        tls: None,
        next_connection_delay_ms: 1,
        connections: ConnectionSettings {
            connection_timeout_ms: 60_000,
            max_payload_size: MAX_PACKET_BYTES,
            max_inflight_count: 1000,
            auth: None,
            external_auth: None,
            dynamic_filters: true,
        },
    };
    let config = Config {
        id: 0,
        router: RouterConfig {
            max_connections: 10_010,
            max_outgoing_packet_count: 2000,
            max_segment_size: 100 * 1024 * 1024,
            max_segment_count: 10,
            ..RouterConfig::default()
        },
        v4: Some(HashMap::from([("v4".to_string(), server)])),
        ..Config::default()
    };
    let mut broker = rumqttd::Broker::new(config);
    let mut links = Vec::new();
    for id in ids {
        let (tx, rx) = broker
            .link(id)
            .map_err(|e| anyhow::anyhow!("the embedded broker's link: {e}"))?;
        links.push(LocalLink { tx, rx });
    }
    std::thread::Builder::new()
        .name("mqtt-broker".into())
        .spawn(move || {
            let _ = broker.start();
        })?;
    let deadline = Instant::now() + Duration::from_secs(10);
    while TcpStream::connect_timeout(&listen, Duration::from_millis(200)).is_err() {
        if Instant::now() > deadline {
            bail!("the embedded MQTT broker did not start listening on {listen}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(links)
}

/// As [`serve_loop`], over the embedded broker's in-process link (blocking: run it in a thread
/// of its own). `stop` is looked at between messages, at least every 100 ms.
pub fn serve_local(shared: &Shared, link: LocalLink, stop: &AtomicBool, log: &Log) -> Result<()> {
    let LocalLink { mut tx, mut rx } = link;
    tx.subscribe(FIELD_FILTER)
        .map_err(|e| anyhow::anyhow!("subscribing on the embedded broker: {e}"))?;
    shared.connected.store(true, Ordering::SeqCst);
    log(&format!("mqtt: subscribed to {FIELD_FILTER}"));
    while !stop.load(Ordering::SeqCst) {
        let n = match rx.recv_deadline(Instant::now() + Duration::from_millis(100)) {
            Ok(Some(n)) => n,
            Ok(None) | Err(rumqttd::local::LinkError::RecvTimeout(_)) => continue,
            Err(e) => bail!("the embedded broker's link failed: {e}"),
        };
        let f = match n {
            rumqttd::Notification::Forward(f) => f,
            // the router paused this link (its buffer was full): ask for more, as its TCP
            // connections do
            rumqttd::Notification::Unschedule => {
                rx.ready()
                    .map_err(|e| anyhow::anyhow!("the embedded broker's link failed: {e}"))?;
                continue;
            }
            _ => continue,
        };
        let topic = String::from_utf8_lossy(&f.publish.topic);
        let h = shared
            .runtime
            .lock()
            .expect("no panic holds the lock")
            .on_message(&topic, &f.publish.payload);
        for line in &h.log {
            log(line);
        }
        if let Some(c) = h.command
            && let Err(e) = tx.publish(signal_topic(&c.id), c.to_json())
        {
            log(&format!("{}: command not published: {e}", c.id));
        }
    }
    log("serve: stopped");
    Ok(())
}

fn options(client_id: &str, broker: &BrokerUrl) -> MqttOptions {
    let mut o = MqttOptions::new(client_id, broker.host.clone(), broker.port);
    o.set_keep_alive(Duration::from_secs(10));
    o.set_max_packet_size(MAX_PACKET_BYTES, MAX_PACKET_BYTES);
    o.set_inflight(1000);
    o
}

/// Small messages answered one by one: no Nagle delay.
fn network() -> rumqttc::NetworkOptions {
    let mut n = rumqttc::NetworkOptions::new();
    n.set_tcp_nodelay(true);
    n
}

/// What the serve loop shares with the HTTP API.
pub struct Shared {
    /// The intersections.
    pub runtime: Mutex<Runtime>,
    /// Whether the broker connection is up.
    pub connected: AtomicBool,
}

/// Serves `shared`'s intersections over `broker` until `shutdown` turns true: each message is
/// handled to its end (a request's command published) before shutdown is looked at; then the
/// outgoing commands are flushed and the client disconnects. A lost broker is retried with
/// backoff (0.1 s doubling to 5 s); meanwhile the cabinets run their own fallback.
pub async fn serve_loop(
    shared: Arc<Shared>,
    broker: BrokerUrl,
    client_id: &str,
    mut shutdown: tokio::sync::watch::Receiver<bool>,
    log: Log,
) -> Result<()> {
    let (client, mut events) = rumqttc::AsyncClient::new(options(client_id, &broker), 65_536);
    events.set_network_options(network());
    let mut backoff = Duration::from_millis(100);
    loop {
        let event = tokio::select! {
            biased;
            _ = shutdown.changed() => break,
            e = events.poll() => e,
        };
        match event {
            Ok(Event::Incoming(Packet::ConnAck(_))) => {
                backoff = Duration::from_millis(100);
                shared.connected.store(true, Ordering::SeqCst);
                client
                    .try_subscribe(FIELD_FILTER, QoS::AtLeastOnce)
                    .context("subscribing")?;
                log(&format!("mqtt: connected to {broker}"));
            }
            Ok(Event::Incoming(Packet::SubAck(_))) => {
                log(&format!("mqtt: subscribed to {FIELD_FILTER}"));
            }
            Ok(Event::Incoming(Packet::Publish(p))) => {
                let h = shared
                    .runtime
                    .lock()
                    .expect("no panic holds the lock")
                    .on_message(&p.topic, &p.payload);
                for line in &h.log {
                    log(line);
                }
                if let Some(c) = h.command
                    && let Err(e) = client.try_publish(
                        signal_topic(&c.id),
                        QoS::AtLeastOnce,
                        false,
                        c.to_json(),
                    )
                {
                    log(&format!("{}: command not published: {e}", c.id));
                }
            }
            Ok(_) => {}
            Err(e) => {
                if shared.connected.swap(false, Ordering::SeqCst) {
                    log(&format!("mqtt: lost {broker}: {e}; reconnecting"));
                }
                tokio::select! {
                    _ = shutdown.changed() => break,
                    _ = tokio::time::sleep(backoff) => {}
                }
                backoff = (backoff * 2).min(Duration::from_secs(5));
            }
        }
    }
    // flush: the commands queued go out before the disconnect
    if shared.connected.load(Ordering::SeqCst) {
        let _ = client.try_disconnect();
        let deadline = tokio::time::Instant::now() + Duration::from_secs(2);
        while let Ok(Ok(e)) = tokio::time::timeout_at(deadline, events.poll()).await {
            if matches!(e, Event::Outgoing(rumqttc::Outgoing::Disconnect)) {
                break;
            }
        }
    }
    log("serve: stopped");
    Ok(())
}

/// The field's link over MQTT: a blocking client whose connection runs in a thread of its
/// own, handing the commands of its intersection over.
pub struct MqttLink {
    client: rumqttc::Client,
    topic: String,
    commands: mpsc::Receiver<Command>,
}

impl MqttLink {
    /// Connects to `broker` as the field of intersection `id` and subscribes to its commands
    /// (waits for the broker's acknowledgement).
    pub fn connect(broker: &BrokerUrl, id: &str) -> Result<MqttLink> {
        let client_id = format!("greentime-field-{id}-{}", std::process::id());
        let (client, mut connection) = rumqttc::Client::new(options(&client_id, broker), 65_536);
        connection.eventloop.set_network_options(network());
        let (tx, rx) = mpsc::channel();
        let (ready_tx, ready_rx) = mpsc::channel();
        let sub = client.clone();
        let signal = signal_topic(id);
        std::thread::Builder::new()
            .name("field-mqtt".into())
            .spawn(move || {
                for event in connection.iter() {
                    match event {
                        Ok(Event::Incoming(Packet::ConnAck(_))) => {
                            let _ = sub.try_subscribe(signal.clone(), QoS::AtLeastOnce);
                        }
                        Ok(Event::Incoming(Packet::SubAck(_))) => {
                            let _ = ready_tx.send(Ok(()));
                        }
                        Ok(Event::Incoming(Packet::Publish(p))) => {
                            if let Ok(c) = Command::parse(&p.payload)
                                && tx.send(c).is_err()
                            {
                                return;
                            }
                        }
                        Ok(Event::Outgoing(rumqttc::Outgoing::Disconnect)) => return,
                        Ok(_) => {}
                        Err(e) => {
                            let _ = ready_tx.send(Err(e.to_string()));
                            std::thread::sleep(Duration::from_millis(200));
                        }
                    }
                }
            })?;
        match ready_rx.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => bail!("cannot reach the MQTT broker {broker}: {e}"),
            Err(_) => bail!("the MQTT broker {broker} did not answer within 10 s"),
        }
        Ok(MqttLink {
            client,
            topic: field_topic(id),
            commands: rx,
        })
    }
}

impl Link for MqttLink {
    fn send(&mut self, message: Outgoing) -> Result<()> {
        let payload = message.into_bytes();
        self.client
            // telemetry's QoS: a reading late is worth less than the next one, and the broker's
            // acknowledgements would sit behind Nagle's algorithm on its side
            .publish(self.topic.clone(), QoS::AtMostOnce, false, payload)
            .context("publishing")
    }

    fn command(&mut self, request_seq: u64, timeout: Duration) -> Result<Option<Command>> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.commands.recv_timeout(left) {
                Ok(c) if c.request_seq == request_seq => return Ok(Some(c)),
                Ok(_) => {} // an answer to an earlier request, come late
                Err(mpsc::RecvTimeoutError::Timeout) => return Ok(None),
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    bail!("the MQTT connection ended")
                }
            }
        }
    }
}

impl Drop for MqttLink {
    fn drop(&mut self) {
        let _ = self.client.disconnect();
    }
}

/// A free TCP port on `host` (bound and released: for tests and the embedded broker's `:0`).
pub fn free_addr(host: &str) -> Result<SocketAddr> {
    let addr = (host, 0).to_socket_addrs()?.next().context("no address")?;
    Ok(std::net::TcpListener::bind(addr)?.local_addr()?)
}
