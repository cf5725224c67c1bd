//! The client against a real `sumo` (PyPI package `eclipse-sumo`, installed by the project's
//! setup). Fails, rather than skips, when `sumo` is missing.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use greentime_traci::constants::*;
use greentime_traci::{Batch, Reply, TraciError, Value, connect_with_retry, free_port};

fn find_sumo() -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join("sumo"))
        .find(|p| p.is_file())
        .unwrap_or_else(|| {
            panic!(
                "`sumo` was not found on PATH. Run the project's setup \
                 (`pip install eclipse-sumo`, which puts `sumo` on PATH) and retry."
            )
        })
}

/// Kills and reaps the child unless it was waited for (covers panics and error paths).
struct ChildGuard(Option<Child>);

impl ChildGuard {
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("child already reaped")
    }

    /// Waits up to `timeout` for a normal exit, then kills.
    fn wait(mut self, timeout: Duration) -> Option<ExitStatus> {
        let mut child = self.0.take()?;
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(status);
            }
            thread::sleep(Duration::from_millis(20));
        }
        let _ = child.kill();
        let _ = child.wait();
        None
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn launch(sumo: &Path, net: &Path, port: u16) -> ChildGuard {
    let child = Command::new(sumo)
        .arg("-n")
        .arg(net)
        .args(["--remote-port", &port.to_string()])
        .args(["--num-clients", "1", "--step-length", "1"])
        .args(["--no-step-log", "true", "--duration-log.disable", "true"])
        .args(["--no-warnings", "true"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .expect("failed to start sumo");
    ChildGuard(Some(child))
}

#[test]
fn drives_a_real_sumo() {
    let sumo = find_sumo();
    let net = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/second-ring-road/intersection.net.xml");
    assert!(net.is_file(), "missing {}", net.display());

    let port = free_port().unwrap();
    let mut guard = launch(&sumo, &net, port);
    let mut conn = connect_with_retry(port, guard.child(), Duration::from_secs(30))
        .expect("could not connect to sumo");

    let (api, software) = conn.get_version().unwrap();
    assert_eq!(api, TRACI_API_VERSION);
    assert!(software.starts_with("SUMO 1.28.0"), "{software}");

    let sub = conn
        .subscribe(
            CMD_SUBSCRIBE_LANE_VARIABLE,
            "W2C_0",
            &[LAST_STEP_VEHICLE_HALTING_NUMBER],
            INVALID_DOUBLE_VALUE,
            INVALID_DOUBLE_VALUE,
        )
        .unwrap();
    assert_eq!(sub.i32(LAST_STEP_VEHICLE_HALTING_NUMBER), Some(0));

    for i in 1..=10 {
        let results = conn.simulation_step(0.0).unwrap();
        assert_eq!(results.len(), 1, "step {i}");
        assert_eq!(results[0].id, "W2C_0");
        assert_eq!(conn.time(), Some(f64::from(i)));
    }
    assert_eq!(conn.simulation_time().unwrap(), 10.0);
    let halting = conn
        .subscription(CMD_SUBSCRIBE_LANE_VARIABLE, "W2C_0")
        .and_then(|s| s.i32(LAST_STEP_VEHICLE_HALTING_NUMBER));
    assert_eq!(halting, Some(0)); // the net alone has no traffic

    // Trap 2 is refused client-side; a SUMO error leaves the connection usable.
    assert!(matches!(
        conn.simulation_step(10.0),
        Err(TraciError::Refused(_))
    ));
    assert!(matches!(
        conn.lane_halting_number("no_such_lane"),
        Err(TraciError::Command { command: 0xA3, .. })
    ));
    assert_eq!(conn.lane_vehicle_number("W2C_0").unwrap(), 0);
    assert_eq!(conn.controlled_lanes("C").unwrap().len(), 14);

    conn.set_red_yellow_green_state("C", "rrrGGGrrrrGGGr")
        .unwrap();
    assert_eq!(conn.red_yellow_green_state("C").unwrap(), "rrrGGGrrrrGGGr");
    assert!(matches!(
        conn.set_red_yellow_green_state("C", "rrr"),
        Err(TraciError::Refused(_))
    ));

    // One batched round trip, the step sent last.
    let mut batch = Batch::new();
    batch
        .step(12.0)
        .get(CMD_GET_SIM_VARIABLE, VAR_TIME, "", &[])
        .set(
            CMD_SET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            "C",
            &Value::from("GrrGGGgGrrGGGg"),
        );
    let replies = conn.send_batch(&batch).unwrap();
    // The get ran before the step (trap 3).
    assert_eq!(
        replies[0].as_ref().unwrap(),
        &Reply::Value(Value::Double(10.0))
    );
    assert_eq!(replies[1].as_ref().unwrap(), &Reply::Ok);
    assert_eq!(replies[2].as_ref().unwrap(), &Reply::Stepped);
    assert_eq!(conn.time(), Some(12.0));
    assert_eq!(conn.simulation_time().unwrap(), 12.0);

    // A one-step batch stays one message.
    let mut batch = Batch::new();
    batch
        .get(CMD_GET_SIM_VARIABLE, VAR_TIME, "", &[])
        .get(
            CMD_GET_LANE_VARIABLE,
            LAST_STEP_VEHICLE_NUMBER,
            "W2C_0",
            &[],
        )
        .step(0.0);
    let replies = conn.send_batch(&batch).unwrap();
    assert_eq!(
        replies[0].as_ref().unwrap(),
        &Reply::Value(Value::Double(12.0))
    );
    assert_eq!(replies[1].as_ref().unwrap(), &Reply::Value(Value::Int(0)));
    assert_eq!(replies[2].as_ref().unwrap(), &Reply::Stepped);
    assert_eq!(conn.time(), Some(13.0));

    conn.close().unwrap();
    let status = guard
        .wait(Duration::from_secs(20))
        .expect("sumo did not exit after close");
    assert!(status.success(), "sumo exited with {status}");
}
