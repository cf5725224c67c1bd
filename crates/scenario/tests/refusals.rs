//! What the native engine does not model is refused, naming the feature, the element and the
//! fix; what it models passes. On the suite's T-junction (protected phases) and on a
//! netconvert default program with a permissive left.

use std::path::{Path, PathBuf};

use greentime_scenario::Scenario;
use greentime_scenario::routes::RouteSet;
use greentime_scenario::support::{Refusal, demand_refusals, signal_refusals};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn t_junction() -> Scenario {
    Scenario::from_net(&repo("scenarios/suite/t-junction/net.net.xml"), "C")
        .unwrap()
        .0
}

/// The refusals of a route file's text on the T-junction.
fn refusals(routes: &str) -> Vec<Refusal> {
    let s = t_junction();
    let set = RouteSet::parse(&[("my.rou.xml", routes)], &s.net, 0).unwrap();
    let real = set.realise(&s.net, 0, 0, 600).unwrap();
    demand_refusals(&s, &set, &real)
}

const QUIET: &str = r#"<vType id="car" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>"#;

#[test]
fn the_suite_t_junction_runs_natively() {
    let s = t_junction();
    assert!(signal_refusals(&s).is_empty());
    let r = refusals(&format!(
        r#"<routes>{QUIET}<flow id="we" type="car" begin="0" end="600" vehsPerHour="600"><route edges="W2C C2E"/></flow>
        <flow id="es" type="car" begin="0" end="600" probability="0.1"><route edges="E2C C2S"/></flow>
        <trip id="t" type="car" depart="3" from="S2C" to="C2W"/></routes>"#
    ));
    assert!(r.is_empty(), "{r:?}");
}

#[test]
fn a_permissive_left_from_a_shared_lane_is_not_refused() {
    // netconvert's own program for this layout: the east left (link 2) is `g` while the
    // westbound through and right (links 5-7) are green; its lane also carries the through
    // movement, and it waits at an internal junction, which the native engine models
    let s = Scenario::from_net(
        &repo("tests/fixtures/long-ids/net.net.xml"),
        "cluster_junction_cut_from_a_city_scale_scenario_by_netconvert_000000001",
    )
    .unwrap()
    .0;
    let r = signal_refusals(&s);
    assert!(r.is_empty(), "{r:?}");
}

#[test]
fn a_lane_change_the_route_needs_is_refused() {
    // lane 0 of E2C leads only to C2W: a left turner starting there would have to change lanes
    let r = refusals(&format!(
        r#"<routes>{QUIET}<vehicle id="left0" type="car" depart="0" departLane="0"><route edges="E2C C2S"/></vehicle></routes>"#
    ));
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].feature, "lane changes a route needs");
    assert_eq!(
        r[0].element,
        "vehicle `left0` (departLane=\"0\") may start on lane `E2C_0`, which does not lead along `E2C C2S` without a lane change"
    );
    assert!(r[0].fix.contains("departLane=\"best\""), "{}", r[0].fix);
    // departLane="free" may pick that lane too; "best" picks a lane that leads on
    assert_eq!(refusals(&format!(r#"<routes>{QUIET}<vehicle id="f" type="car" depart="0" departLane="free"><route edges="E2C C2S"/></vehicle></routes>"#)).len(), 1);
    assert!(refusals(&format!(r#"<routes>{QUIET}<vehicle id="b" type="car" depart="0" departLane="best"><route edges="E2C C2S"/></vehicle></routes>"#)).is_empty());
}

#[test]
fn lane_changes_for_speed_gain_are_refused_unless_switched_off() {
    // two lanes of W2C lead to C2E: SUMO's default type changes between them
    let r = refusals(
        r#"<routes><flow id="we" begin="0" end="600" vehsPerHour="600"><route edges="W2C C2E"/></flow></routes>"#,
    );
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(
        r[0].feature,
        "lane changes for speed gain and to keep right (SUMO's LC2013)"
    );
    assert_eq!(
        r[0].element,
        "vehicle `we.0` of type `DEFAULT_VEHTYPE` on `W2C C2E`: 2 lanes of `W2C` lead to `C2E`, and SUMO changes between them"
    );
    assert!(
        r[0].fix.contains("lcSpeedGain=\"0\" lcKeepRight=\"0\""),
        "{}",
        r[0].fix
    );
    // a one-lane approach has nothing to change to
    assert!(refusals(r#"<routes><flow id="se" begin="0" end="600" vehsPerHour="300"><route edges="S2C C2E"/></flow></routes>"#).is_empty());
}

#[test]
fn routes_beyond_the_light_types_and_elements_are_refused() {
    let r = refusals(&format!(
        r#"<routes>{QUIET}<vehicle id="long" type="car" depart="0"><route edges="W2C C2E E2C"/></vehicle></routes>"#
    ));
    assert_eq!(
        r[0].feature,
        "routes over junctions the native engine does not model"
    );
    assert_eq!(
        r[0].element,
        "vehicle `long` drives `W2C C2E E2C`: no lane of `C2E` leads to `E2C`"
    );
    let r = refusals(
        r#"<routes><vType id="idm" carFollowModel="IDM" lcSpeedGain="0" lcKeepRight="0"/><vehicle id="v" type="idm" depart="0"><route edges="S2C C2E"/></vehicle></routes>"#,
    );
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(
        r[0].feature,
        "vehicle type attribute carFollowModel=\"IDM\""
    );
    assert!(
        r[0].element.starts_with("vType `idm` (my.rou.xml, line 1)"),
        "{}",
        r[0].element
    );
    let r = refusals(
        r#"<routes><vType id="a" actionStepLength="0.5"/><vType id="e" emissionClass="PHEMlight/PC_G_EU4"/><vehicle id="v" type="a" depart="0"><route edges="S2C C2E"/></vehicle><vehicle id="w" type="e" depart="1"><route edges="S2C C2E"/></vehicle></routes>"#,
    );
    let features: Vec<&str> = r.iter().map(|r| r.feature.as_str()).collect();
    assert_eq!(
        features,
        [
            "vehicle type attribute actionStepLength=\"0.5\"",
            "vehicle type attribute emissionClass=\"PHEMlight/PC_G_EU4\""
        ]
    );
    let r = refusals(
        r#"<routes><person id="p" depart="0"><walk edges="S2C C2E"/></person><vehicle id="v" depart="0" departPos="free"><route edges="S2C C2E"/></vehicle><vehicle id="s" depart="1"><route edges="S2C C2E"/><stop lane="C2E_0" endPos="50" duration="10"/></vehicle></routes>"#,
    );
    let features: Vec<&str> = r.iter().map(|r| r.feature.as_str()).collect();
    assert_eq!(
        features,
        [
            "persons and containers (pedestrians)",
            "<stop> in a vehicle or route",
            "departPos=\"free\""
        ],
        "{r:?}"
    );
    assert_eq!(r[0].element, "<person id=\"p\"> at my.rou.xml, line 1");
}

#[test]
fn signal_letters_the_native_engine_does_not_model_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let src = repo("scenarios/second-ring-road");
    std::fs::copy(
        src.join("intersection.net.xml"),
        dir.path().join("intersection.net.xml"),
    )
    .unwrap();
    let text = std::fs::read_to_string(src.join("scenario.toml")).unwrap().replace(
        "green = \"rrrGGGrrrrGGGr\"",
        "green = \"rrrGGGrrrrGGGr\"\ntransitions = [{ state = \"rrryyyrrrryyyr\", duration_s = 3 }, { state = \"uuurrrrrrrrrrr\", duration_s = 1 }]",
    );
    let path = dir.path().join("my.toml");
    std::fs::write(&path, text).unwrap();
    let s = Scenario::from_file(&path).unwrap();
    let r = signal_refusals(&s);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].feature, "signal state red-yellow (`u`)");
    assert_eq!(
        r[0].element,
        "phase `east-west through + right` state \"uuurrrrrrrrrrr\""
    );
    assert_eq!(
        r[0].fix,
        "run it with `--backend sumo`, or use only G, g, y and r"
    );
    // the study's plan has none
    assert!(signal_refusals(&Scenario::default_scenario()).is_empty());
}

#[test]
fn routes_through_a_priority_junction_before_the_light_are_not_refused() {
    // issue 13's approach networks: a minor road joins at priority junction P, 200 m before C
    let (s, _) =
        Scenario::from_net(&repo("tests/fixtures/priority-approach/net.net.xml"), "C").unwrap();
    let path = repo("tests/fixtures/priority-approach/demand.rou.xml");
    let set = RouteSet::from_files(&[&path], &s.net, 0).unwrap();
    let real = set.realise(&s.net, 0, 0, 600).unwrap();
    let r = demand_refusals(&s, &set, &real);
    assert!(r.is_empty(), "{r:?}");
    assert!(real.departures.iter().any(|d| d.edges.len() == 3));
}
