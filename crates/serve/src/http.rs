//! The HTTP API: health, status per intersection, current and recent decisions, and the
//! metrics in Prometheus' text format.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Router;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Json, Response};
use axum::routing::get;
use serde_json::json;

use crate::mqtt::Shared;

/// The API's routes over `shared`.
pub fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/health", get(health))
        .route("/status", get(status))
        .route("/intersections/:id", get(intersection))
        .route("/intersections/:id/decisions", get(decisions))
        .route("/metrics", get(metrics))
        .with_state(shared)
}

async fn health(State(s): State<Arc<Shared>>) -> Json<serde_json::Value> {
    let n = s.runtime.lock().expect("no panic holds the lock").len();
    Json(json!({
        "status": "ok",
        "intersections": n,
        "broker_connected": s.connected.load(Ordering::SeqCst),
    }))
}

async fn status(State(s): State<Arc<Shared>>) -> Json<serde_json::Value> {
    Json(
        s.runtime
            .lock()
            .expect("no panic holds the lock")
            .status_json(),
    )
}

fn not_found(id: &str) -> Response {
    (
        StatusCode::NOT_FOUND,
        Json(json!({"error": format!("no intersection `{id}`")})),
    )
        .into_response()
}

async fn intersection(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    let rt = s.runtime.lock().expect("no panic holds the lock");
    match rt.intersection_json(&id, false) {
        Some(v) => Json(v).into_response(),
        None => not_found(&id),
    }
}

async fn decisions(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    let rt = s.runtime.lock().expect("no panic holds the lock");
    match rt.get(&id) {
        Some(x) => {
            let recent: Vec<_> = x.recent_commands().cloned().collect();
            Json(json!({"id": id, "current": recent.last(), "recent": recent})).into_response()
        }
        None => not_found(&id),
    }
}

async fn metrics(State(s): State<Arc<Shared>>) -> Response {
    let text = s
        .runtime
        .lock()
        .expect("no panic holds the lock")
        .metrics_text(s.connected.load(Ordering::SeqCst));
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response()
}
