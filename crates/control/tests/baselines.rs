//! The classical baselines against hand-worked situations: each rule's chosen green, and the
//! decision loop's per-second extension with a scripted simulator.

use greentime_control::webster::{CriticalLane, lane_flows_per_hour, split, webster_delay_s};
use greentime_control::{Controller, Decision, GapActuated, MaxPressure, Webster, run_day};
use greentime_scenario::{DayProfile, IntervalCounts, Scenario};
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};

fn lane(s: &Scenario, id: &str) -> usize {
    s.controlled_lane_ids()
        .iter()
        .position(|l| *l == id)
        .unwrap()
}

fn decision<'a>(
    s: &'a Scenario,
    phase: usize,
    readings: &'a [LaneReading],
    downstream: &'a [LaneReading],
) -> Decision<'a> {
    Decision {
        time_s: 0,
        phase,
        green_elapsed_s: 0,
        readings,
        downstream,
        since_last_green_s: 0.0,
        plan: &s.signal,
    }
}

#[test]
fn phase_downstream_lanes_follow_the_green_links() {
    let s = Scenario::default_scenario();
    let ids = s.outgoing_lane_ids();
    let of = |p: usize| -> Vec<&str> {
        let mut v: Vec<&str> = s.signal.phases[p]
            .downstream_lanes
            .iter()
            .map(|&l| ids[l])
            .collect();
        v.sort();
        v
    };
    // east-west through + right: E2C_0 right to C2N_0, E2C_1-2 to C2W_1-2, W2C_0 right to
    // C2S_0, W2C_1-2 to C2E_1-2
    assert_eq!(
        of(0),
        ["C2E_1", "C2E_2", "C2N_0", "C2S_0", "C2W_1", "C2W_2"]
    );
    // east-west left: E2C_3 to C2S_1, W2C_3 to C2N_1
    assert_eq!(of(1), ["C2N_1", "C2S_1"]);
    assert_eq!(ids.len(), 12);
}

#[test]
fn max_pressure_green_follows_upstream_minus_downstream() {
    let s = Scenario::default_scenario();
    let mut r = vec![LaneReading::default(); 12];
    // phase 0 serves E2C_0-2 and W2C_0-2: 6 + 4 + 4 + 2 + 3 + 5 = 24 halting
    for (id, h) in [
        ("E2C_0", 6),
        ("E2C_1", 4),
        ("E2C_2", 4),
        ("W2C_0", 2),
        ("W2C_1", 3),
        ("W2C_2", 5),
    ] {
        r[lane(&s, id)].halting = h;
    }
    r[lane(&s, "N2C_0")].halting = 50; // not served by phase 0
    let ids = s.outgoing_lane_ids();
    let mut down = vec![LaneReading::default(); 12];
    for (id, v) in [("C2W_1", 2), ("C2E_2", 2), ("C2S_1", 9)] {
        down[ids.iter().position(|l| *l == id).unwrap()].vehicles = v;
    }
    let d = decision(&s, 0, &r, &down);
    // P = 24 − (2 + 2) = 20 (C2S_1 is not downstream of phase 0)
    assert_eq!(MaxPressure::pressure(&d), 20.0);
    let mut mp = MaxPressure {
        threshold_veh: 40.0,
    };
    assert!((mp.green_s(&d) - (15.0 + 20.0 / 40.0 * 45.0)).abs() < 1e-12);
    // phase 1 serves E2C_3, W2C_3 (no halting) and leads to C2S_1 (9 vehicles): P < 0 → minimum
    let d1 = decision(&s, 1, &r, &down);
    assert_eq!(MaxPressure::pressure(&d1), -9.0);
    assert_eq!(mp.green_s(&d1), 15.0);
    // a pressure beyond T saturates at the maximum
    let mut tight = MaxPressure {
        threshold_veh: 10.0,
    };
    assert_eq!(tight.green_s(&d), 60.0);
}

#[test]
fn gap_actuated_extends_only_on_a_served_lane_within_the_gap() {
    let s = Scenario::default_scenario();
    let mut r = vec![
        LaneReading {
            since_detection_s: 10.0,
            ..LaneReading::default()
        };
        12
    ];
    let mut gap = GapActuated::default();
    let down = vec![LaneReading::default(); 12];
    assert_eq!(gap.green_s(&decision(&s, 0, &r, &down)), 15.0);
    assert!(!gap.extend(&decision(&s, 0, &r, &down)));
    // a vehicle 1 s ago on N2C_0, which phase 0 does not serve: no extension
    r[lane(&s, "N2C_0")].since_detection_s = 1.0;
    assert!(!gap.extend(&decision(&s, 0, &r, &down)));
    // exactly the max gap does not extend (SUMO: gap < max-gap); just under it does
    r[lane(&s, "W2C_2")].since_detection_s = 3.0;
    assert!(!gap.extend(&decision(&s, 0, &r, &down)));
    r[lane(&s, "W2C_2")].since_detection_s = 2.9;
    assert!(gap.extend(&decision(&s, 0, &r, &down)));
    // and phase 2 (north-south through) is extended by N2C_0
    assert!(gap.extend(&decision(&s, 2, &r, &down)));
}

/// A simulator whose only content is a detector script: lane `lane` sees vehicles until
/// `busy_until_s`, then nothing (no lane: the readings never change).
struct Scripted {
    time_s: u32,
    lane: Option<usize>,
    busy_until_s: u32,
    readings: Vec<LaneReading>,
    down: Vec<LaneReading>,
    holds: Vec<(u32, u32)>,
    states: Vec<(u32, String)>,
    sensors: Sensors,
}

impl Scripted {
    fn new(lane: usize, busy_until_s: u32) -> Scripted {
        Scripted {
            time_s: 0,
            lane: Some(lane),
            busy_until_s,
            readings: vec![
                LaneReading {
                    since_detection_s: 100.0,
                    ..LaneReading::default()
                };
                12
            ],
            down: vec![LaneReading::default(); 12],
            holds: Vec::new(),
            states: Vec::new(),
            sensors: Sensors::ALL,
        }
    }
}

impl Simulator for Scripted {
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        self.states.push((self.time_s, state.to_string()));
        Ok(())
    }
    fn hold_signal(&mut self, steps: u32) {
        self.holds.push((self.time_s, steps));
    }
    fn step(&mut self) -> Result<StepStats, SimError> {
        self.time_s += 1;
        let t = self.time_s;
        if let Some(lane) = self.lane {
            self.readings[lane].since_detection_s = if t <= self.busy_until_s {
                0.0
            } else {
                f64::from(t - self.busy_until_s)
            };
        }
        Ok(StepStats::default())
    }
    fn time_s(&self) -> u32 {
        self.time_s
    }
    fn readings(&self) -> &[LaneReading] {
        &self.readings
    }
    fn outgoing_readings(&self) -> &[LaneReading] {
        &self.down
    }
    fn sensors(&self) -> Sensors {
        self.sensors
    }
    fn finish(&mut self) -> Result<RunTotals, SimError> {
        Ok(RunTotals::default())
    }
}

#[test]
fn the_loop_extends_a_green_second_by_second_until_the_gap_is_out() {
    let s = Scenario::default_scenario();
    // W2C_1 (phase 0) busy until t = 25: after the 15-s minimum the green is extended while
    // the gap is < 3 s, i.e. through t = 27 (gap 2 s); at t = 28 the gap is 3 s → 28-s green
    let mut sim = Scripted::new(lane(&s, "W2C_1"), 25);
    let run = run_day(
        &mut sim,
        &s.signal,
        &mut GapActuated::default(),
        28 + 3 + 15,
    )
    .unwrap();
    assert_eq!(run.greens[0].green_s, 28);
    assert_eq!(run.greens[1].time_s, 31, "yellow of 3 s follows the green");
    assert_eq!(run.greens[1].green_s, 15, "phase 1 gets no detections");
    // the simulator was promised the 15-s minimum at once, then one step at a time
    assert_eq!(sim.holds[0], (0, 15));
    assert!(sim.holds[1..14].iter().all(|&(_, n)| n == 1));
    assert_eq!(sim.holds[13], (27, 1));
    assert_eq!(sim.holds[14], (28, 3), "then the yellow");
    assert_eq!(sim.states[1].0, 28);
    assert_eq!(sim.states[1].1, s.signal.phases[0].yellow());
}

#[test]
fn the_loop_caps_an_extended_green_at_the_maximum() {
    let s = Scenario::default_scenario();
    let mut sim = Scripted::new(lane(&s, "E2C_0"), 10_000);
    let run = run_day(&mut sim, &s.signal, &mut GapActuated::default(), 200).unwrap();
    assert_eq!(run.greens[0].green_s, 60);
    assert_eq!(run.greens[1].time_s, 63);
    assert_eq!(run.greens[1].green_s, 15);
    // phase 2 does not serve E2C_0 either; phase 0 comes round again at 63 + 18 + 18 + 18
    assert_eq!(run.greens[4].time_s, 117);
    assert_eq!(run.greens[4].green_s, 60);
}

#[test]
fn webster_uses_the_formula_when_the_greens_fit() {
    // Y = 0.8: C0 = (1.5·12 + 5) / 0.2 = 115 s, greens (115 − 12)·0.2/0.8 = 25.75 s
    let c = |y: f64| CriticalLane {
        flow_vps: y * 0.5,
        flow_ratio: y,
    };
    let (cycle, optimum, greens) =
        split(&[c(0.2), c(0.2), c(0.2), c(0.2)], 12.0, &[(15.0, 60.0); 4]);
    assert!((optimum - 115.0).abs() < 1e-9);
    assert!((cycle - 115.0).abs() < 1e-9);
    for g in greens {
        assert!((g - 25.75).abs() < 1e-9);
    }
    // unequal but feasible: y = 0.3, 0.15, 0.2, 0.15 → Y = 0.8, C0 = 115, greens 103·y/0.8
    let (cycle, _, greens) = split(
        &[c(0.3), c(0.15), c(0.2), c(0.15)],
        12.0,
        &[(15.0, 60.0); 4],
    );
    assert!((cycle - 115.0).abs() < 1e-9);
    for (g, want) in greens.iter().zip([38.625, 19.3125, 25.75, 19.3125]) {
        assert!((g - want).abs() < 1e-9, "{g} vs {want}");
    }
}

#[test]
fn webster_light_traffic_gets_the_shortest_cycle_and_oversaturation_the_longest() {
    let c = |y: f64| CriticalLane {
        flow_vps: y * 0.5,
        flow_ratio: y,
    };
    // Y = 0.4: C0 = 23/0.6 = 38.3 s would give 6.6-s greens; the shortest cycle whose greens
    // fit is 12 + 4·15 = 72 s, and Webster's delay grows with the cycle from there
    let light = [c(0.1), c(0.1), c(0.1), c(0.1)];
    let (cycle, optimum, greens) = split(&light, 12.0, &[(15.0, 60.0); 4]);
    assert!((optimum - 23.0 / 0.6).abs() < 1e-9);
    assert_eq!(cycle, 72.0);
    assert_eq!(greens, vec![15.0; 4]);
    let d72 = webster_delay_s(&light, 72.0, &greens);
    let d73 = webster_delay_s(&light, 73.0, &[15.25; 4]);
    assert!(d72 < d73);
    // Y = 1.2: every cycle oversaturates; the plan takes the longest, 12 + 4·60 = 252 s
    let (cycle, optimum, greens) = split(&[c(0.3); 4], 12.0, &[(15.0, 60.0); 4]);
    assert!(optimum.is_infinite());
    assert_eq!(cycle, 252.0);
    assert_eq!(greens, vec![60.0; 4]);
}

#[test]
fn webster_holds_short_phases_at_the_minimum_and_keeps_the_cycle() {
    let c = |y: f64| CriticalLane {
        flow_vps: y * 0.5,
        flow_ratio: y,
    };
    // Y = 0.6: C0 = 23/0.4 = 57.5 s would give the light phases 3.8 s
    let crit = [c(0.3), c(0.05), c(0.2), c(0.05)];
    let (cycle, _, greens) = split(&crit, 12.0, &[(15.0, 60.0); 4]);
    // the two light phases are held at 15 s and the rest shared 0.3 : 0.2
    assert_eq!(greens[1], 15.0);
    assert_eq!(greens[3], 15.0);
    assert!((greens[0] / greens[2] - 1.5).abs() < 1e-9);
    assert!(greens[0] < 60.0);
    assert!((greens.iter().sum::<f64>() + 12.0 - cycle).abs() < 1e-9);
    assert_eq!(cycle.fract(), 0.0, "a whole-second cycle");
    // the chosen cycle has less delay than its neighbours
    for other in [cycle - 1.0, cycle + 1.0] {
        let eff = other - 12.0 - 30.0;
        let g = [eff * 0.6, 15.0, eff * 0.4, 15.0];
        assert!(webster_delay_s(&crit, other, &g) > webster_delay_s(&crit, cycle, &greens));
    }
}

#[test]
fn webster_lane_flows_split_each_movement_over_its_lanes_per_hour() {
    let s = Scenario::default_scenario();
    let names: Vec<&str> = s.movements.iter().map(|m| m.name.as_str()).collect();
    let mut veh = vec![0.0; names.len()];
    veh[names.iter().position(|n| *n == "EBT").unwrap()] = 30.0; // W2C_1, W2C_2
    veh[names.iter().position(|n| *n == "SBR").unwrap()] = 10.0; // N2C_0
    veh[names.iter().position(|n| *n == "SBT").unwrap()] = 20.0; // N2C_0
    let profile = DayProfile {
        label: "test".into(),
        intervals: vec![
            IntervalCounts {
                start_s: 3600,
                end_s: 5400,
                veh: veh.clone(),
            },
            IntervalCounts {
                start_s: 5400,
                end_s: 7200,
                veh,
            },
        ],
    };
    // an interval spanning two hours is shared between them in proportion to the overlap
    let long = DayProfile {
        label: "long".into(),
        intervals: vec![IntervalCounts {
            start_s: 1800,
            end_s: 9000,
            veh: profile.intervals[0].veh.clone(),
        }],
    };
    let spread = lane_flows_per_hour(&s, &long, 1.0);
    let w2c_1 = lane(&s, "W2C_1");
    // 15 vehicles on W2C_1 over 7200 s: 3.75 in 00:30-01:00, 7.5 in hour 1, 3.75 in 02:00-02:30
    assert!((spread[0][w2c_1] - 3.75).abs() < 1e-12);
    assert!((spread[1][w2c_1] - 7.5).abs() < 1e-12);
    assert!((spread[2][w2c_1] - 3.75).abs() < 1e-12);
    assert_eq!(spread[3][w2c_1], 0.0);

    let flows = lane_flows_per_hour(&s, &profile, 2.0);
    assert_eq!(flows.len(), 24);
    assert!(flows[0].iter().all(|&f| f == 0.0));
    // hour 1: EBT 2 × 30 × 2 (scale) / 2 lanes = 60 veh/h on each; N2C_0 (10 + 20) × 2 × 2 = 120
    assert_eq!(flows[1][lane(&s, "W2C_1")], 60.0);
    assert_eq!(flows[1][lane(&s, "W2C_2")], 60.0);
    assert_eq!(flows[1][lane(&s, "N2C_0")], 120.0);
    assert_eq!(flows[1].iter().sum::<f64>(), 240.0);

    // the controller switches plans at the top of the hour
    let sat = vec![1800.0; 12];
    let mut w = Webster::design(&s, &profile, 2.0, &sat);
    assert_eq!(w.lost_time_s, 12.0);
    let r = vec![LaneReading::default(); 12];
    let down = r.clone();
    let mut d = decision(&s, 0, &r, &down);
    d.time_s = 3599;
    assert_eq!(w.green_s(&d), w.plans[0].greens_s[0]);
    d.time_s = 3600;
    assert_eq!(w.green_s(&d), w.plans[1].greens_s[0]);
    // hour 1, phase 0's critical lane: 60/1800; phase 2's: N2C_0 at 120/1800
    assert!((w.plans[1].flow_ratios[0] - 60.0 / 1800.0).abs() < 1e-12);
    assert!((w.plans[1].flow_ratios[2] - 120.0 / 1800.0).abs() < 1e-12);
}

#[test]
fn the_loop_refuses_a_controller_whose_readings_the_simulator_lacks() {
    let s = Scenario::default_scenario();
    let mut sim = Scripted::new(0, 0);
    sim.sensors = Sensors {
        detectors: false,
        ..Sensors::ALL
    };
    let e = run_day(&mut sim, &s.signal, &mut GapActuated::default(), 100).unwrap_err();
    assert!(
        e.to_string().contains("gap-actuated") && e.to_string().contains("detectors"),
        "{}",
        e
    );
    assert_eq!(sim.time_s, 0, "nothing ran");
    // max-pressure needs only the outgoing lanes, which this simulator has
    let run = run_day(
        &mut sim,
        &s.signal,
        &mut MaxPressure {
            threshold_veh: 50.0,
        },
        100,
    )
    .unwrap();
    assert_eq!(run.metrics.sim_seconds, 100.0);
}

#[test]
fn webster_shares_give_a_capped_phase_excess_to_the_others() {
    let c = |y: f64| CriticalLane {
        flow_vps: y * 0.5,
        flow_ratio: y,
    };
    // oversaturated (Y = 1.04): the longest cycle, 12 + 4·60 = 252 s; with the heavy phases
    // capped at 60 s their excess goes to the light ones, so all four get 60 s (no green is
    // held at a bound it no longer needs)
    let (cycle, _, greens) = split(
        &[c(0.02), c(0.5), c(0.5), c(0.02)],
        12.0,
        &[(15.0, 60.0); 4],
    );
    assert!((cycle - 252.0).abs() < 1e-6, "{cycle} {greens:?}");
    assert!(
        (greens.iter().sum::<f64>() - 240.0).abs() < 1e-6,
        "{greens:?}"
    );
    assert!((greens[1] - 60.0).abs() < 1e-9 && (greens[2] - 60.0).abs() < 1e-9);
    assert!((greens[0] - 60.0).abs() < 1e-6, "{greens:?}");
}

#[test]
fn the_environment_refuses_a_simulator_without_waiting_times_or_crossings() {
    use greentime_control::mdp::{ENV_SENSORS, RewardConfig, RewardForm, RewardPreset, SignalEnv};
    let s = Scenario::default_scenario();
    let env_on = |sensors: Sensors| {
        let mut env = SignalEnv::new(
            Box::new(move |_seed| {
                let mut sim = Scripted::new(0, 0);
                sim.sensors = sensors;
                Ok(sim)
            }),
            &s.signal,
            12,
            600,
            RewardConfig::preset(RewardPreset::Full, RewardForm::Study),
        );
        env.reset(0).map(|_| ())
    };
    for lacking in [
        Sensors {
            waiting: false,
            ..Sensors::ALL
        },
        Sensors {
            counts: false,
            ..Sensors::ALL
        },
    ] {
        let e = env_on(lacking).unwrap_err();
        assert!(
            e.to_string().contains("waiting times") && e.to_string().contains("crossings"),
            "{}",
            e
        );
    }
    assert!(env_on(ENV_SENSORS).is_ok());
}

/// A simulator whose readings never change: each lane's halting count is its index; the
/// readings beyond the halting counts are plausible where the controller declared them and,
/// where it did not, `poison` (NaN, u32::MAX) or other plausible values.
fn frozen(sensors: Sensors, poison: bool) -> Scripted {
    let (waiting, vehicles, crossed, gap, down) = if poison {
        (f64::NAN, u32::MAX, u64::MAX, f64::NAN, u32::MAX)
    } else {
        (7.0, 3, 10, 1.0, 2)
    };
    let mut sim = Scripted::new(0, 0);
    sim.lane = None;
    sim.sensors = sensors;
    sim.readings = (0..12)
        .map(|i| LaneReading {
            halting: i,
            waiting_s: if sensors.waiting { 40.0 } else { waiting },
            vehicles: if sensors.counts { i + 1 } else { vehicles },
            crossed: if sensors.counts { 5 } else { crossed },
            since_detection_s: if sensors.detectors { 2.0 } else { gap },
            ..LaneReading::default()
        })
        .collect();
    sim.down = (0..12)
        .map(|i| LaneReading {
            vehicles: if sensors.outgoing { i % 4 } else { down },
            ..LaneReading::default()
        })
        .collect();
    sim
}

#[test]
fn controllers_read_nothing_they_did_not_declare() {
    use greentime_control::{Actuated, FixedTime};
    let s = Scenario::default_scenario();
    let controllers: Vec<Box<dyn Fn() -> Box<dyn Controller>>> = vec![
        Box::new(|| Box::new(FixedTime { green_s: 30.0 })),
        Box::new(|| {
            Box::new(Actuated {
                threshold_veh: 20.0,
            })
        }),
        Box::new(|| {
            Box::new(MaxPressure {
                threshold_veh: 20.0,
            })
        }),
        Box::new(|| Box::new(GapActuated::default())),
    ];
    for make in &controllers {
        let greens = |poison: bool| {
            let mut c = make();
            let mut sim = frozen(c.sensors(), poison);
            let run = run_day(&mut sim, &s.signal, c.as_mut(), 900)
                .unwrap_or_else(|e| panic!("{}: {}", c.name(), e));
            run.greens.iter().map(|g| g.green_s).collect::<Vec<_>>()
        };
        let (plausible, poisoned) = (greens(false), greens(true));
        assert!(plausible.len() > 10);
        // the undeclared readings, poison or not, change no decision
        assert_eq!(plausible, poisoned, "{}", make().name());
    }
}
