//! Starting a run: the scenario's files, the `sumo` process and its TraCI connection.

use std::process::Stdio;
use std::time::Instant;

use greentime_scenario::routes::Realisation;
use greentime_scenario::{ArrivalStream, Demand, Scenario};
use greentime_simulator::{SimError, with_sources};
use greentime_traci::{TraciError, connect_with_retry, free_port};

use super::failure::read_tail;
use super::{CoreSharing, DEFAULT_START_TIMEOUT, SumoOptions, SumoSim, WorkDir, traci};
use crate::core_share::SharedCore;
use crate::export::{Routes, export_scenario};
use crate::locate::SumoError;
use crate::locate::find_checked_sumo;
use crate::reaper::{QUIET_ARGS, SumoChild, TempFolder, sumo_command};

impl SumoSim {
    /// Writes the scenario for `demand`, starts `sumo`, connects and subscribes.
    pub fn launch(
        scenario: &Scenario,
        demand: &Demand,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        Self::launch_with(scenario, Some(demand), None, opts)
    }

    /// As [`SumoSim::launch`], with one run's vehicles of route files.
    pub fn launch_vehicles(
        scenario: &Scenario,
        real: &Realisation,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        if opts.sensors.counts {
            return Err(SimError::Invalid(
                "the stop-line counts (Sensors::counts) come from the study's flow ids on the SUMO backend; with route files they are not available there (run the native engine, or a controller without counts)".into(),
            ));
        }
        Self::launch_with(scenario, None, Some(real), opts)
    }

    fn launch_with(
        scenario: &Scenario,
        demand: Option<&Demand>,
        real: Option<&Realisation>,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        let bin = find_checked_sumo(opts.sumo_bin.as_deref())?;
        let dir = match &opts.keep_dir {
            Some(p) => WorkDir::Kept(p.clone()),
            None => WorkDir::Temp(
                TempFolder::new()
                    .map_err(|e| SumoError::io("cannot create a temporary directory", e))?,
            ),
        };
        let arrivals;
        let routes = match (demand, real) {
            (_, Some(real)) => Routes::Realisation(real),
            // the arrival times the native engine draws for the same seed (common random
            // numbers: the two simulators differ only in their models)
            (Some(demand), None) => {
                arrivals = ArrivalStream::new(demand.clone(), opts.seed).collect(opts.horizon_s);
                Routes::Arrivals(demand, &arrivals)
            }
            (None, None) => return Err(SimError::Invalid("no demand for SUMO".into())),
        };
        let exported = export_scenario(
            dir.path(),
            scenario,
            routes,
            &opts.vtype,
            None,
            opts.horizon_s,
        )?;
        let stderr_path = dir.path().join("sumo.stderr");
        let timeout = opts.start_timeout.unwrap_or(DEFAULT_START_TIMEOUT);
        let started = Instant::now();
        let mut last_error = None;
        // the port may be taken between picking and SUMO binding it: SUMO exits, and is
        // started again on a new port, within the one start-up deadline
        for _attempt in 0..3 {
            let left = timeout.saturating_sub(started.elapsed());
            if left.is_zero() {
                break;
            }
            let port = free_port().map_err(traci)?;
            let stderr = std::fs::File::create(&stderr_path)
                .map_err(|e| SumoError::io(stderr_path.display().to_string(), e))?;
            let mut cmd = sumo_command(&bin);
            cmd.arg("-n")
                .arg(&exported.net)
                .arg("-r")
                .arg(&exported.routes)
                .args([
                    "--remote-port",
                    &port.to_string(),
                    "--num-clients",
                    "1",
                    "--seed",
                    &opts.seed.to_string(),
                ])
                .args(["--begin", &opts.begin_s.to_string()])
                .args(["--step-length", "1"])
                .args(QUIET_ARGS)
                .arg("--tripinfo-output")
                .arg(dir.path().join("tripinfo.xml"))
                .args(["--device.emissions.probability", "1"])
                .args(
                    opts.sensors
                        .detectors
                        .then(|| ["-a".into(), exported.detectors.clone().into_os_string()])
                        .into_iter()
                        .flatten(),
                )
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(stderr);
            let mut child = SumoChild::spawn(&mut cmd)
                .map_err(|e| SumoError::io(format!("cannot start {}", bin.display()), e))?;
            match connect_with_retry(port, child.child_mut(), left) {
                Ok(conn) => {
                    let core = (opts.cores == CoreSharing::OneCore)
                        .then(|| SharedCore::pin(child.id()))
                        .flatten();
                    return Self::start(child, core, conn, dir, scenario, demand, opts);
                }
                Err(e) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    let said = read_tail(&stderr_path);
                    let said = if said.is_empty() {
                        String::new()
                    } else {
                        format!("; sumo said: {said}")
                    };
                    if matches!(e, TraciError::Timeout(_)) {
                        return Err(SimError::Stopped {
                            message: format!(
                                "{} did not accept a TraCI connection within {:.1} s of its start (the start-up limit is {} s: it is still loading its inputs, or hung), so it was stopped{said}",
                                bin.display(),
                                started.elapsed().as_secs_f64(),
                                timeout.as_secs_f64()
                            ),
                            cause: Some(Box::new(traci(e))),
                        });
                    }
                    last_error = Some((format!("{}{said}", with_sources(&e)), traci(e)));
                }
            }
        }
        let (what, cause) = match last_error {
            Some((what, cause)) => (what, Some(Box::new(cause))),
            None => ("no time left to start it".to_string(), None),
        };
        Err(SimError::Stopped {
            message: format!(
                "could not connect to sumo within {} s: {what}",
                timeout.as_secs_f64()
            ),
            cause,
        })
    }
}
