//! `learning-curve`: training logs (episode delay against steps) as SVG.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_study::evaluate::evaluate;
use greentime_study::output::check_file;

#[derive(Debug, Clone, Args)]
pub struct CurveArgs {
    /// Policy directories (their train_log.csv), one line each.
    #[arg(long = "policy", required = true)]
    pub policies: Vec<PathBuf>,
    /// SVG file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Baseline reference lines from fixed-time and actuated on the average weekday, seeds 0-4.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub baselines: bool,
}

/// `learning-curve`: episode delay against training steps, as SVG.
pub fn curve_cmd(args: &CurveArgs) -> Result<()> {
    use greentime_study::figures::{Series, line_chart};
    check_file(&args.out)?;
    let mut series = Vec::new();
    for dir in &args.policies {
        let log = greentime_study::train_log::read_log(dir)?;
        let points = greentime_study::train_log::delay_curve(&log);
        let label = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        series.push(Series { label, points });
    }
    let mut refs = Vec::new();
    if args.baselines {
        let inputs = greentime_study::Inputs::default_for(
            greentime_scenario::DaySpec::AverageWeekday,
            1.0,
            86_400,
        );
        let runs = evaluate(
            None,
            &inputs,
            &[0, 1, 2, 3, 4],
            greentime_study::Backend::Native,
            None,
            50.0,
        )?;
        for r in runs {
            let d = r.mean_delay_s();
            refs.push((format!("{} ({d:.1} s/veh)", r.controller), d));
        }
    }
    line_chart(
        &args.out,
        "PPO training: delay of each training episode",
        "training steps (thousands of decisions)",
        "episode delay (s/veh)",
        &series,
        &refs,
    )?;
    outln!("wrote {}", args.out.display())?;
    Ok(())
}
