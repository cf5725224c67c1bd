//! `MetricsRecorder` on a hand-worked sequence of steps: every number below is worked out in
//! the comments from the inputs, not taken from a run.

use greentime_simulator::{
    HourMetrics, LaneReading, Metrics, MetricsRecorder, RunTotals, StepStats,
};

fn step(halting: u32, departed: u32) -> StepStats {
    StepStats {
        halting,
        departed,
        arrived: 0,
    }
}

#[test]
fn a_hand_worked_run_gives_its_delay_queue_emissions_and_hourly_series() {
    let mut r = MetricsRecorder::new();
    // hour 0: three steps
    //   t = 0: 2 halting in the network, 3 departed, controlled lanes halting 1 + 0 = 1
    //   t = 1: 4 halting, 0 departed, lanes 2 + 1 = 3
    r.record_step(0, &step(2, 3), &LaneReading::of_halting(&[1, 0]));
    r.record_green(0, 20.0);
    r.record_step(1, &step(4, 0), &LaneReading::of_halting(&[2, 1]));
    //   t = 3599, the hour's last second: nobody halting or departing, lane 0
    r.record_step(3599, &step(0, 0), &LaneReading::of_halting(&[0]));
    // hour 1: two steps, two greens
    //   t = 3600: 1 halting, 1 departed, lanes 0 + 0 = 0
    //   t = 3601: 0 halting, 0 departed, lanes 1 + 1 = 2
    r.record_step(3600, &step(1, 1), &LaneReading::of_halting(&[0, 0]));
    r.record_green(3600, 30.0);
    r.record_step(3601, &step(0, 0), &LaneReading::of_halting(&[1, 1]));
    r.record_green(3601, 40.0);
    // hour 2: nothing; hour 3: one empty step (no vehicle: every per-vehicle ratio is 0)
    r.record_step(3 * 3600 + 5, &step(0, 0), &LaneReading::of_halting(&[]));

    // two vehicles arrived, 500 g of CO2 and 160 g of fuel between them
    let totals = RunTotals {
        arrived: 2,
        co2_mg: 500_000.0,
        fuel_mg: 160_000.0,
    };
    assert_eq!(
        r.finish(&totals, 0.5),
        Metrics {
            // halting veh·s 2 + 4 + 0 + 1 + 0 + 0 = 7 over 3 + 1 = 4 departed
            delay_s_per_veh: 7.0 / 4.0,
            // controlled-lane halting 1 + 3 + 0 + 0 + 2 + 0 = 6 over 6 recorded steps
            queue_veh: 1.0,
            throughput_veh: 4.0,
            // 500 g / 2 arrived, 160 g / 2 arrived
            co2_g_per_veh: 250.0,
            fuel_g_per_veh: 80.0,
            // (20 + 30 + 40) / 3
            mean_green_s: 30.0,
            decisions: 3.0,
            sim_seconds: 6.0,
            wall_seconds: 0.5,
        }
    );
    let hour = |hour, delay_s_per_veh, queue_veh, mean_green_s, departed_veh| HourMetrics {
        hour,
        delay_s_per_veh,
        queue_veh,
        mean_green_s,
        departed_veh,
    };
    assert_eq!(
        r.hourly(),
        [
            // halting 6 over 3 departed; lanes (1 + 3 + 0) / 3 steps; one green of 20 s
            hour(0, 2.0, 4.0 / 3.0, 20.0, 3.0),
            // halting 1 over 1 departed; lanes (0 + 2) / 2; greens (30 + 40) / 2
            hour(1, 1.0, 1.0, 35.0, 1.0),
            // no step recorded
            hour(2, 0.0, 0.0, 0.0, 0.0),
            // one step, nobody: 0, not NaN
            hour(3, 0.0, 0.0, 0.0, 0.0),
        ]
    );
}

#[test]
fn no_arrival_gives_zero_emissions_per_vehicle_not_nan() {
    let mut r = MetricsRecorder::new();
    r.record_step(0, &step(1, 1), &LaneReading::of_halting(&[1]));
    let m = r.finish(&RunTotals::default(), 0.0);
    assert_eq!((m.co2_g_per_veh, m.fuel_g_per_veh), (0.0, 0.0));
    assert_eq!((m.delay_s_per_veh, m.mean_green_s), (1.0, 0.0));
}
