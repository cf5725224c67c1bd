//! Running `sumo` as a standalone process and reading its outputs.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Instant;

use crate::export::ExportedScenario;
use crate::locate::SumoError;
use crate::reaper::{QUIET_ARGS, SumoChild, sumo_command};

/// Options of a standalone run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// SUMO's `--seed`.
    pub seed: u64,
    /// SUMO's `--end`, s.
    pub end_s: u32,
    /// Write `--fcd-output` (positions and speeds every step) with full precision.
    pub fcd: bool,
    /// Write `--tripinfo-output` with the emissions device on every vehicle.
    pub tripinfo: bool,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// How long `sumo` ran, wall-clock seconds.
    pub wall_seconds: f64,
    /// The FCD file, when asked for.
    pub fcd: Option<PathBuf>,
    /// The tripinfo file, when asked for.
    pub tripinfo: Option<PathBuf>,
}

/// Runs `sumo` on an exported scenario.
pub fn run(
    sumo: &Path,
    scenario: &ExportedScenario,
    opts: &RunOptions,
) -> Result<RunOutput, SumoError> {
    let mut cmd = sumo_command(sumo);
    cmd.arg("-c")
        .arg(&scenario.config)
        .args([
            "--seed",
            &opts.seed.to_string(),
            "--end",
            &opts.end_s.to_string(),
        ])
        .args(QUIET_ARGS);
    let fcd = opts.fcd.then(|| scenario.dir.join("fcd.xml"));
    if let Some(f) = &fcd {
        cmd.arg("--fcd-output").arg(f).args(["--precision", "10"]);
    }
    let tripinfo = opts.tripinfo.then(|| scenario.dir.join("tripinfo.xml"));
    if let Some(t) = &tripinfo {
        cmd.arg("--tripinfo-output")
            .arg(t)
            .args(["--device.emissions.probability", "1"]);
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let start = Instant::now();
    let io = |e| SumoError::io(format!("{}: cannot run sumo", sumo.display()), e);
    let mut child = SumoChild::spawn(&mut cmd).map_err(io)?;
    let (status, stderr) = child.wait_with_stderr().map_err(io)?;
    let wall_seconds = start.elapsed().as_secs_f64();
    if !status.success() {
        return Err(SumoError::Failed(format!(
            "{} exited with {status}: {}",
            sumo.display(),
            stderr.trim()
        )));
    }
    Ok(RunOutput {
        wall_seconds,
        fcd,
        tripinfo,
    })
}

/// One vehicle at one step of an FCD file.
#[derive(Debug, Clone, PartialEq)]
pub struct FcdRecord {
    /// The step's time, s.
    pub time_s: f64,
    /// The vehicle's id.
    pub id: String,
    /// The lane it is on.
    pub lane: String,
    /// Its front's position along the lane, m.
    pub pos_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
}

fn read(path: &Path) -> Result<String, SumoError> {
    std::fs::read_to_string(path).map_err(|e| SumoError::io(path.display().to_string(), e))
}

fn num(path: &Path, n: roxmltree::Node, attr: &str) -> Result<f64, SumoError> {
    n.attribute(attr)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| SumoError::Output {
            path: path.display().to_string(),
            message: format!("<{}> lacks a numeric `{attr}`", n.tag_name().name()),
        })
}

/// Reads an `--fcd-output` file.
pub fn read_fcd(path: &Path) -> Result<Vec<FcdRecord>, SumoError> {
    let text = read(path)?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| SumoError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let mut out = Vec::new();
    for step in doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("timestep"))
    {
        let time_s = num(path, step, "time")?;
        for v in step.children().filter(|n| n.has_tag_name("vehicle")) {
            out.push(FcdRecord {
                time_s,
                id: v.attribute("id").unwrap_or_default().to_string(),
                lane: v.attribute("lane").unwrap_or_default().to_string(),
                pos_m: num(path, v, "pos")?,
                speed_mps: num(path, v, "speed")?,
            });
        }
    }
    Ok(out)
}

/// Totals over a tripinfo file: arrived vehicles, CO2 and fuel (mg).
pub fn read_tripinfo_emissions(path: &Path) -> Result<(u64, f64, f64), SumoError> {
    let text = read(path)?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| SumoError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let (mut n, mut co2, mut fuel) = (0u64, 0.0, 0.0);
    for trip in doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("tripinfo"))
    {
        n += 1;
        if let Some(e) = trip.children().find(|c| c.has_tag_name("emissions")) {
            co2 += num(path, e, "CO2_abs")?;
            fuel += num(path, e, "fuel_abs")?;
        }
    }
    Ok((n, co2, fuel))
}

/// The network's halting count after each step, from a `--summary-output` file.
pub fn read_summary_halting(path: &Path) -> Result<Vec<u32>, SumoError> {
    let text = read(path)?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| SumoError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    doc.root_element()
        .children()
        .filter(|n| n.has_tag_name("step"))
        .map(|n| num(path, n, "halting").map(|h| h as u32))
        .collect()
}
