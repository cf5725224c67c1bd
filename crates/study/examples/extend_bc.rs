//! Experiment: behaviour cloning of gap-actuated on the extend task, then PPO (not committed).
use std::time::Instant;

use greentime_control::extend_mdp::extend_observation;
use greentime_control::{Controller, Decision, GapActuated, run_day};
use greentime_rl::{NoCallback, Ppo, PpoConfig, VecEnv};
use greentime_scenario::DaySpec;
use greentime_simulator::Sensors;
use greentime_study::Inputs;
use greentime_study::extend::{ExtendEnv, ExtendPolicyController};

struct Rec { gap: GapActuated, obs: Vec<f32>, act: Vec<f32> }
impl Controller for Rec {
    fn name(&self) -> String { "rec".into() }
    fn green_s(&mut self, d: &Decision<'_>) -> f64 { self.gap.green_s(d) }
    fn extend(&mut self, d: &Decision<'_>) -> bool {
        let a = self.gap.extend(d);
        self.obs.extend(extend_observation(d));
        self.act.push(if a { 1.0 } else { -1.0 });
        a
    }
    fn sensors(&self) -> Sensors { Sensors::ALL }
}

fn eval(inputs: &Inputs, c: &mut dyn Controller) -> f64 {
    let mut s = 0.0;
    for seed in 0..5 {
        let mut e = inputs.engine(seed, Sensors::ALL).unwrap();
        s += run_day(&mut e, &inputs.scenario.signal, c, 86400).unwrap().metrics.delay_s_per_veh;
    }
    s / 5.0
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let steps: u64 = a.get(1).and_then(|x| x.parse().ok()).unwrap_or(300_000);
    let lr: f64 = a.get(2).and_then(|x| x.parse().ok()).unwrap_or(1e-4);
    let log_std: f64 = a.get(3).and_then(|x| x.parse().ok()).unwrap_or(-1.0);
    let gamma: f64 = a.get(4).and_then(|x| x.parse().ok()).unwrap_or(0.99);
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.0, 86400);
    let t0 = Instant::now();
    let mut rec = Rec { gap: GapActuated { max_gap_s: 2.0 }, obs: vec![], act: vec![] };
    for seed in 1000..1003 {
        let mut e = inputs.engine(seed, Sensors::ALL).unwrap();
        run_day(&mut e, &inputs.scenario.signal, &mut rec, 86400).unwrap();
    }
    println!("{} samples, {:.1}% hold ({:.1}s)", rec.act.len(), 100.0 * rec.act.iter().filter(|&&x| x > 0.0).count() as f64 / rec.act.len() as f64, t0.elapsed().as_secs_f64());
    let cfg = PpoConfig { total_timesteps: steps, gamma, learning_rate: lr, log_std_init: log_std, normalize_obs: true, normalize_reward: true, n_envs: 2, n_steps: 4096, batch_size: 2048, ..PpoConfig::default() };
    let envs: Vec<ExtendEnv> = (0..cfg.n_envs).map(|_| ExtendEnv::new(&inputs, 1)).collect();
    let mut venv = VecEnv::new(envs, 100).unwrap();
    let mut ppo = Ppo::new(cfg, venv.obs_dim()).unwrap();
    let mse = ppo.imitate(&rec.obs, &rec.act, 30).unwrap();
    println!("bc mse {mse:.4} ({:.1}s)", t0.elapsed().as_secs_f64());
    let mut c = ExtendPolicyController { policy: ppo.policy().unwrap(), name: "bc".into(), decision_interval_s: 1 };
    println!("bc: {:.3}  gap2: {:.3}", eval(&inputs, &mut c), eval(&inputs, &mut GapActuated { max_gap_s: 2.0 }));
    if steps > 0 {
        let t1 = Instant::now();
        let r = ppo.learn(&mut venv, &mut NoCallback).unwrap();
        for l in r.logs.iter().step_by((r.logs.len() / 12).max(1)) {
            let d = l.extra.iter().find(|(n, _)| n == "delay_s_per_veh").map(|x| x.1);
            println!("{} steps, delay {:?}, std {:.3} kl {:.4}", l.num_timesteps, d, l.update.std, l.update.approx_kl);
        }
        println!("ppo {:.1}s", t1.elapsed().as_secs_f64());
        let mut c = ExtendPolicyController { policy: ppo.policy().unwrap(), name: "bc+ppo".into(), decision_interval_s: 1 };
        println!("bc+ppo: {:.3}", eval(&inputs, &mut c));
    }
}
