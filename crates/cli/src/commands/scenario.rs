//! `scenario init` (a scenario file from a SUMO net's own program) and `scenario show` (what a
//! scenario holds, and what the native engine would refuse).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use greentime_scenario::init::{active_program, scenario_from_net, scenario_toml};
use greentime_scenario::support::signal_refusals;
use greentime_scenario::{Net, Scenario};

/// `greentime scenario ...`
#[derive(Debug, Clone, Args)]
pub struct ScenarioCmd {
    #[command(subcommand)]
    pub command: ScenarioSub,
}

/// The scenario subcommands.
#[derive(Debug, Clone, Subcommand)]
pub enum ScenarioSub {
    /// Write a scenario file from a SUMO net: the traffic light's phases, transitions and
    /// bounds from its `<tlLogic>`, the links and the movements from its connections.
    Init(InitArgs),
    /// Print a scenario: links, lanes, movements, phases, detectors, and what the native
    /// engine supports or refuses.
    Show(ShowArgs),
}

/// `scenario init`.
#[derive(Debug, Clone, Args)]
pub struct InitArgs {
    /// The SUMO network (.net.xml).
    #[arg(long)]
    pub net: PathBuf,
    /// Id of the traffic light to control (`scenario init` lists them when it is wrong).
    #[arg(long)]
    pub tls: String,
    /// The scenario file to write (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// `scenario show`.
#[derive(Debug, Clone, Args)]
pub struct ShowArgs {
    /// The scenario file (TOML); default: the embedded Second Ring Road intersection (or
    /// `--net`/`--sumocfg`, shown as `scenario init` would write it).
    pub file: Option<PathBuf>,
    /// The scenario and, with route files, their demand: what the native engine would refuse
    /// of those vehicles is listed too.
    #[command(flatten)]
    pub inputs: crate::inputs::ScenarioArgs,
}

/// Runs `scenario init|show`.
pub fn scenario_cmd(cmd: &ScenarioCmd) -> Result<()> {
    match &cmd.command {
        ScenarioSub::Init(a) => init(a),
        ScenarioSub::Show(a) => show(a),
    }
}

/// The path of `target` as seen from the directory of `from` (a file): relative when both
/// can be made absolute, so the scenario file keeps working when its folder moves.
fn relative_to(target: &Path, from: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).ok();
    let (Some(t), Some(f)) = (abs(target), abs(from)) else {
        return target.display().to_string();
    };
    let base = f.parent().map(Path::to_path_buf).unwrap_or_default();
    let (tc, bc): (Vec<_>, Vec<_>) = (t.components().collect(), base.components().collect());
    let common = tc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..bc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c);
    }
    out.display().to_string()
}

fn init(a: &InitArgs) -> Result<()> {
    if a.out.exists() && !a.force {
        anyhow::bail!(
            "--out: {} exists; pass --force to overwrite it",
            a.out.display()
        );
    }
    let net = Net::from_file(&a.net)?;
    let origin = a.net.display().to_string();
    let file = scenario_from_net(&net, &origin, &relative_to(&a.net, &a.out), &a.tls)?;
    let text = scenario_toml(&file, &net, &origin);
    // the file must load as written
    let check = Scenario::build(
        &toml::from_str(&text).context("the written scenario does not parse (a bug)")?,
        &a.out.display().to_string(),
        net.clone(),
        String::new(),
        origin.clone(),
    );
    check.with_context(|| format!("the scenario for `{}` does not validate", a.tls))?;
    std::fs::write(&a.out, &text).with_context(|| format!("cannot write {}", a.out.display()))?;
    let phases = file.phases.len();
    crate::outln!(
        "wrote {}: traffic light `{}`, {phases} green phases, {} movements (`greentime scenario show {}` lists them)",
        a.out.display(),
        a.tls,
        file.movements.len(),
        a.out.display()
    )
}

fn show(a: &ShowArgs) -> Result<()> {
    let mut args = a.inputs.clone();
    if a.file.is_some() {
        args.scenario = a.file.clone();
    }
    if args.routes.is_empty() && args.sumocfg.is_none() {
        // the scenario alone: no demand needed
        let scenario = match (&args.scenario, &args.net) {
            (Some(p), _) => crate::inputs::load_scenario(Some(p))?,
            (None, Some(net)) => {
                let tls = args.tls.as_deref().ok_or_else(|| {
                    anyhow::anyhow!("--net needs --tls (the traffic light to show)")
                })?;
                Scenario::from_net(net, tls)?.0
            }
            (None, None) => crate::inputs::load_scenario(None)?,
        };
        return crate::out::print(&describe(&scenario));
    }
    let inputs = args.load()?;
    let mut text = describe(&inputs.scenario);
    if inputs.routes.is_some() {
        let signal = greentime_scenario::support::signal_refusals(&inputs.scenario).len();
        let demand: Vec<_> = inputs
            .native_refusals(0)?
            .into_iter()
            .skip(signal)
            .collect();
        let _ = writeln!(
            text,
            "\ndemand: {}: native engine {}",
            inputs.demand_label(),
            if demand.is_empty() {
                "supports its vehicles (seed 0)".to_string()
            } else {
                format!(
                    "refuses {} of its kinds of vehicles (seed 0):",
                    demand.len()
                )
            }
        );
        for r in &demand {
            let _ = writeln!(text, "  - {r}");
        }
    }
    crate::out::print(&text)
}

/// The text of `scenario show`.
pub fn describe(s: &Scenario) -> String {
    let mut t = String::new();
    let net = &s.net;
    let _ = writeln!(
        t,
        "scenario `{}`: traffic light `{}` of {}",
        s.name, s.traffic_light, s.net_origin
    );
    if let Some(p) = active_program(net, &s.traffic_light) {
        let _ = writeln!(
            t,
            "the net's program: `{}` ({}), {} states, cycle {} s, offset {} s",
            p.program_id,
            p.kind,
            p.phases.len(),
            p.cycle_s(),
            p.offset_s
        );
    }
    let _ = writeln!(
        t,
        "\nlinks (index: incoming lane > outgoing lane, direction, via; conflicts)"
    );
    let mut links: Vec<_> = net
        .connections
        .iter()
        .filter_map(|c| match &c.tl {
            Some((tl, ix)) if *tl == s.traffic_light => Some((*ix, c)),
            _ => None,
        })
        .collect();
    links.sort_by_key(|(ix, _)| *ix);
    for (ix, c) in &links {
        let (foes, yields) = net.tl_link_conflicts(&s.traffic_light, *ix);
        let list = |v: &[usize]| {
            if v.is_empty() {
                "-".to_string()
            } else {
                v.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            }
        };
        let _ = writeln!(
            t,
            "  {ix:>3}: {} > {} ({}), via {}; foes {}; yields to {}",
            net.lanes[c.from].id,
            net.lanes[c.to].id,
            c.dir,
            c.via.map_or("-".to_string(), |v| net.lanes[v].id.clone()),
            list(&foes),
            list(&yields)
        );
    }
    let _ = writeln!(
        t,
        "\ncontrolled lanes (observation order): length, speed limit, upstream detector"
    );
    for (k, (&l, pos)) in s.controlled_lanes.iter().zip(&s.detector_pos_m).enumerate() {
        let lane = &net.lanes[l];
        let _ = writeln!(
            t,
            "  {k:>3}: {} {:.1} m, {:.2} m/s, detector at {:.1} m ({:.1} m before the stop line)",
            lane.id,
            lane.length_m,
            lane.speed_mps,
            pos,
            lane.length_m - pos
        );
    }
    let _ = writeln!(t, "\nmovements (counts-file columns)");
    for m in &s.movements {
        let _ = writeln!(
            t,
            "  {}: {} > {} on lanes {:?}",
            m.name, m.from_edge, m.to_edge, m.lanes
        );
    }
    let _ = writeln!(
        t,
        "\nphases (cycle {} s with the program's greens, offset {} s; fixed-time green {} s)",
        s.signal.cycle_s(),
        s.signal.offset_s,
        s.signal.fixed_green_s
    );
    for (k, p) in s.signal.phases.iter().enumerate() {
        let _ = writeln!(
            t,
            "  {k}: `{}` green {} for {} s (bounds {}-{} s), serves lanes {:?}",
            p.name, p.green, p.program_green_s, p.min_green_s, p.max_green_s, p.served_lanes
        );
        for st in &p.transition {
            let _ = writeln!(t, "       then {} for {} s", st.state, st.duration_s);
        }
    }
    let refusals = signal_refusals(s);
    if refusals.is_empty() {
        let _ = writeln!(t, "\nnative engine: supports this scenario's signal plan");
    } else {
        let _ = writeln!(
            t,
            "\nnative engine: refuses this scenario ({} {}):",
            refusals.len(),
            if refusals.len() == 1 {
                "reason"
            } else {
                "reasons"
            }
        );
        for r in &refusals {
            let _ = writeln!(t, "  - {r}");
        }
        let _ = writeln!(t, "the SUMO backend (`--backend sumo`) runs it as it is");
    }
    t
}
