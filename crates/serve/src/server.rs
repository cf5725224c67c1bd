//! `serve` as one call: the embedded broker (unless an external one is given), the HTTP API
//! and the MQTT loop, on a small tokio runtime, until shutdown.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};

use crate::Intersection;
use crate::mqtt::{BrokerUrl, Log, Shared, serve_local, serve_loop, start_embedded_broker};
use crate::runtime::Runtime;

/// Where `serve` listens and connects.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// An external broker; `None` starts the embedded one on `mqtt_listen`.
    pub broker: Option<BrokerUrl>,
    /// The embedded broker's address (port 0: a free one).
    pub mqtt_listen: SocketAddr,
    /// The HTTP API's address (port 0: a free one).
    pub http: SocketAddr,
}

/// Runs `intersections` until `shutdown` turns true (SIGTERM in the command line). Logs
/// `mqtt: embedded broker on ADDR`, `http: listening on ADDR` and `mqtt: subscribed ...` once
/// each is up.
pub fn serve(
    intersections: Vec<Intersection>,
    opts: &ServeOptions,
    shutdown: tokio::sync::watch::Receiver<bool>,
    log: Log,
) -> Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let local = match &opts.broker {
        Some(_) => None,
        None => {
            let addr = if opts.mqtt_listen.port() == 0 {
                crate::mqtt::free_addr(&opts.mqtt_listen.ip().to_string())?
            } else {
                opts.mqtt_listen
            };
            let link = start_embedded_broker(addr)?;
            log(&format!("mqtt: embedded broker on {addr}"));
            Some(link)
        }
    };
    let shared = Arc::new(Shared {
        runtime: Mutex::new(Runtime::new(intersections)),
        connected: AtomicBool::new(false),
    });
    rt.block_on(async {
        let listener = tokio::net::TcpListener::bind(opts.http)
            .await
            .with_context(|| format!("--http {}: cannot listen", opts.http))?;
        log(&format!("http: listening on {}", listener.local_addr()?));
        let app = crate::http::router(shared.clone());
        let mut http_stop = shutdown.clone();
        let http = tokio::spawn(async move {
            axum::serve(listener, app)
                .with_graceful_shutdown(async move {
                    let _ = http_stop.changed().await;
                })
                .await
        });
        match (local, &opts.broker) {
            (Some(link), _) => {
                let stop = Arc::new(AtomicBool::new(false));
                let (s, st, l) = (shared.clone(), stop.clone(), log.clone());
                let worker = tokio::task::spawn_blocking(move || serve_local(&s, link, &st, &l));
                let mut wait = shutdown.clone();
                let _ = wait.changed().await;
                stop.store(true, std::sync::atomic::Ordering::SeqCst);
                worker.await??;
            }
            (None, Some(broker)) => {
                let client_id = format!("greentime-serve-{}", std::process::id());
                serve_loop(shared, broker.clone(), &client_id, shutdown, log).await?;
            }
            (None, None) => unreachable!("a broker or the embedded one"),
        }
        http.await??;
        Ok(())
    })
}
