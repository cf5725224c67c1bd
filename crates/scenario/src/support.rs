//! What the native engine models, and clear refusals for what it does not: a run that would
//! need an unmodelled feature is refused before it starts, naming the feature, the element and
//! the fix, so that no result is silently wrong.

use std::fmt;

use crate::scenario::Scenario;

/// Why the native engine cannot run a scenario (or a demand) as SUMO would.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// The feature the native engine does not model.
    pub feature: String,
    /// The element that needs it (link index, lane, vehicle id, ...).
    pub element: String,
    /// What to do instead.
    pub fix: String,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}; {}", self.feature, self.element, self.fix)
    }
}

/// The usual way out: SUMO runs what the native engine does not model.
pub const USE_SUMO: &str = "run it with `--backend sumo`";

/// One error message for a list of refusals: the first in full, and how many follow.
pub fn refusal_message(refusals: &[Refusal]) -> String {
    let mut m = format!(
        "the native engine does not model this scenario as SUMO would: {}",
        refusals[0]
    );
    for r in refusals.iter().skip(1).take(4) {
        m += &format!("\n  also {r}");
    }
    if refusals.len() > 5 {
        m += &format!("\n  and {} more of these kinds", refusals.len() - 5);
    }
    m
}

/// The refusals of the signal plan: permissive greens that must yield to a foe green at the
/// same time (`g` with a green foe), and signal letters other than `G g y r`.
pub fn signal_refusals(s: &Scenario) -> Vec<Refusal> {
    let mut out = Vec::new();
    let link_name = |ix: usize| -> String {
        s.net
            .connections
            .iter()
            .find(|c| {
                c.tl.as_ref()
                    .is_some_and(|(t, i)| *t == s.traffic_light && *i == ix)
            })
            .map_or_else(
                || format!("link {ix}"),
                |c| {
                    format!(
                        "link {ix} ({} > {})",
                        s.net.lanes[c.from].id, s.net.lanes[c.to].id
                    )
                },
            )
    };
    for p in &s.signal.phases {
        let states = std::iter::once(&p.green).chain(p.transition.iter().map(|t| &t.state));
        for state in states {
            if let Some(c) = state.chars().find(|c| "usoO".contains(*c)) {
                let what = match c {
                    'u' => "red-yellow (`u`)",
                    's' => "stop sign (`s`, right on red)",
                    'o' => "signal off, blinking (`o`)",
                    _ => "signal off, no signal (`O`)",
                };
                out.push(Refusal {
                    feature: format!("signal state {what}"),
                    element: format!("phase `{}` state \"{state}\"", p.name),
                    fix: format!("{USE_SUMO}, or use only G, g, y and r"),
                });
                continue;
            }
            for (ix, foes) in yielding_in(s, state) {
                let Some(why) = unmodelled_yield(s, ix) else {
                    continue;
                };
                let foes: Vec<String> = foes.iter().map(|&j| link_name(j)).collect();
                out.push(Refusal {
                    feature: format!("permissive green (`g`) that must yield, {why}"),
                    element: format!(
                        "{} in phase `{}` (state \"{state}\") yields to {}, green at the same time",
                        link_name(ix),
                        p.name,
                        foes.join(", ")
                    ),
                    fix: format!(
                        "{USE_SUMO} (the native engine models a permissive turn that waits at its internal junction), or build the net with internal junctions (netconvert's default) or give the turn its own protected phase"
                    ),
                });
            }
        }
    }
    out
}

/// Why the native engine cannot yet yield on traffic-light link `ix` as SUMO does (`None`
/// when it can: a turn that enters the junction and waits at its internal junction, `cont`).
fn unmodelled_yield(s: &Scenario, ix: usize) -> Option<&'static str> {
    let net = &s.net;
    let conn = net.connections.iter().position(|c| {
        c.tl.as_ref()
            .is_some_and(|(t, i)| *t == s.traffic_light && *i == ix)
    })?;
    let cont = net.junctions.iter().any(|j| {
        j.links
            .iter()
            .position(|&l| l == conn)
            .is_some_and(|r| j.requests.get(r).is_some_and(|q| q.cont))
    });
    if !cont {
        return Some("without an internal junction to wait at");
    }
    None
}

/// Why the native engine cannot drive `edges` (`None` when it can): an edge or a connection
/// between two edges missing, or a junction on the way that is neither the controlled light nor
/// a priority junction (`M`/`m` links), such as another traffic light, right-before-left
/// (`=`), stop signs (`s`, `w`) or a zipper (`Z`).
fn unmodelled_route(s: &Scenario, edges: &[String]) -> Option<String> {
    let net = &s.net;
    if net.edge(&edges[0]).is_none() {
        return Some(format!("edge `{}` is not in the net", edges[0]));
    }
    for w in edges.windows(2) {
        let Some(edge) = net.edge(&w[0]) else {
            return Some(format!("edge `{}` is not in the net", w[0]));
        };
        let c = net
            .connections
            .iter()
            .find(|c| edge.lanes.contains(&c.from) && net.lanes[c.to].edge == w[1]);
        let Some(c) = c else {
            return Some(format!("no lane of `{}` leads to `{}`", w[0], w[1]));
        };
        match &c.tl {
            Some((t, _)) if *t != s.traffic_light => {
                return Some(format!(
                    "it crosses traffic light `{t}` (from `{}` to `{}`); the native engine runs one light's program",
                    w[0], w[1]
                ));
            }
            Some(_) => {}
            None if c.state != "M" && c.state != "m" => {
                return Some(format!(
                    "the link from `{}` to `{}` has state `{}`, a junction rule the native engine does not model",
                    w[0], w[1], c.state
                ));
            }
            None => {}
        }
    }
    None
}

/// The permissive greens of `state`: each `g` link that yields to a link green at the same
/// time, with those links.
fn yielding_in(s: &Scenario, state: &str) -> Vec<(usize, Vec<usize>)> {
    let bytes = state.as_bytes();
    let mut out = Vec::new();
    for (ix, &c) in bytes.iter().enumerate() {
        if c != b'g' {
            continue;
        }
        let (_, yields_to) = s.net.tl_link_conflicts(&s.traffic_light, ix);
        let green_foes: Vec<usize> = yields_to
            .into_iter()
            .filter(|&j| matches!(bytes.get(j), Some(b'G' | b'g')))
            .collect();
        if !green_foes.is_empty() {
            out.push((ix, green_foes));
        }
    }
    out
}

/// The permissive greens of the signal plan that must yield (phase index, link index): empty
/// for a plan of protected movements only.
pub fn yielding_greens(s: &Scenario) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (k, p) in s.signal.phases.iter().enumerate() {
        let states = std::iter::once(&p.green).chain(p.transition.iter().map(|t| &t.state));
        for state in states {
            for (ix, _) in yielding_in(s, state) {
                if !out.contains(&(k, ix)) {
                    out.push((k, ix));
                }
            }
        }
    }
    out
}

/// The refusals of a run's vehicles (and the route files' other elements): routes beyond the
/// light's own edges, departure lanes from which the route needs a lane change, vehicle types
/// with models or parameters the native engine does not have, departure rules it does not
/// model. Each kind is reported once per route, lane rule and type.
pub fn demand_refusals(
    s: &Scenario,
    set: &crate::routes::RouteSet,
    real: &crate::routes::Realisation,
) -> Vec<Refusal> {
    use crate::routes::depart::{DepartLane, DepartPos};
    let mut out: Vec<Refusal> = set.unsupported.clone();
    let net = &s.net;
    let tl = &s.traffic_light;
    // edges into the light and out of it
    let mut incoming: Vec<&str> = Vec::new();
    let mut outgoing: Vec<&str> = Vec::new();
    for c in &net.connections {
        if c.tl.as_ref().is_some_and(|(t, _)| t == tl) {
            incoming.push(&net.lanes[c.from].edge);
            outgoing.push(&net.lanes[c.to].edge);
        }
    }
    for (k, t) in real.types.iter().enumerate() {
        if !real.departures.iter().any(|d| d.vtype == k) {
            continue;
        }
        for a in &t.unsupported {
            out.push(Refusal {
                feature: format!("vehicle type attribute {a}"),
                element: format!("vType `{}` ({})", t.id, t.origin),
                fix: format!(
                    "{USE_SUMO}; the native engine has SUMO's Krauss model with 1-s action steps, LC2013's defaults and the HBEFA4 classes SUMO gives cars, taxis, vans, trucks, trailers, buses and coaches"
                ),
            });
        }
    }
    let mut seen = std::collections::HashSet::new();
    for d in &real.departures {
        // (one check per route, lane rule, type and kind of position)
        let key = (
            std::sync::Arc::as_ptr(&d.edges) as usize,
            d.lane,
            d.vtype,
            std::mem::discriminant(&d.pos),
        );
        if !seen.insert(key) {
            continue;
        }
        let route = d.edges.join(" ");
        let e0 = &d.edges[0];
        let through = d.edges.len() >= 2;
        if let Some(why) = unmodelled_route(s, &d.edges) {
            out.push(Refusal {
                feature: "routes over junctions the native engine does not model".into(),
                element: format!("vehicle `{}` drives `{route}`: {why}", d.id),
                fix: format!(
                    "{USE_SUMO}; the native engine drives routes through the controlled light `{tl}` and through priority junctions (links `M` and `m`)"
                ),
            });
            continue;
        }
        if matches!(d.pos, DepartPos::Free) {
            out.push(Refusal {
                feature: "departPos=\"free\"".into(),
                element: format!("vehicle `{}`", d.id),
                fix: format!("{USE_SUMO}, or give departPos a number, base or last"),
            });
        }
        if !through {
            continue;
        }
        let Some(edge) = net.edge(e0) else { continue };
        let vclass = &real.types[d.vtype].vclass;
        let leads = |l: usize| net.route_lane_path(l, &d.edges).is_some();
        let allowed: Vec<usize> = edge
            .lanes
            .iter()
            .copied()
            .filter(|&l| net.lanes[l].allows(vclass))
            .collect();
        let bad: Vec<usize> = match d.lane {
            DepartLane::Index(i) => edge
                .lanes
                .get(i)
                .copied()
                .filter(|&l| !leads(l))
                .into_iter()
                .collect(),
            DepartLane::First => allowed
                .first()
                .copied()
                .filter(|&l| !leads(l))
                .into_iter()
                .collect(),
            DepartLane::Free | DepartLane::Random => {
                allowed.iter().copied().filter(|&l| !leads(l)).collect()
            }
            DepartLane::Allowed | DepartLane::Best | DepartLane::BestProb => {
                if allowed.iter().any(|&l| leads(l)) {
                    Vec::new()
                } else {
                    allowed.clone()
                }
            }
        };
        // SUMO changes lanes for speed gain and to keep right wherever several lanes lead on;
        // the native engine keeps each vehicle on its lane, so it refuses such a route unless
        // the type switches those changes off (as the study's does)
        let leading = allowed.iter().filter(|&&l| leads(l)).count();
        let free_to_change = |key: &str| {
            real.types[d.vtype]
                .attributes
                .iter()
                .find(|(k, _)| k == key)
                .is_none_or(|(_, v)| v.trim().parse::<f64>().ok() != Some(0.0))
        };
        // and on the edges after the first, wherever several lanes lead on along the route
        let later = (1..d.edges.len().saturating_sub(1)).find_map(|k| {
            let edge = net.edge(&d.edges[k])?;
            let on = edge
                .lanes
                .iter()
                .filter(|&&l| net.route_lane_path(l, &d.edges[k..]).is_some())
                .count();
            (on > 1).then_some((on, &d.edges[k], &d.edges[k + 1]))
        });
        if let Some((on, edge, next)) = later
            && (free_to_change("lcSpeedGain") || free_to_change("lcKeepRight"))
        {
            out.push(Refusal {
                feature: "lane changes for speed gain and to keep right (SUMO's LC2013)".into(),
                element: format!(
                    "vehicle `{}` of type `{}` on `{route}`: {on} lanes of `{edge}` lead to `{next}`, and SUMO changes between them",
                    d.id, real.types[d.vtype].id
                ),
                fix: format!(
                    "{USE_SUMO} (lane changing comes with issue 8), or keep vehicles on their lane in SUMO too: lcSpeedGain=\"0\" lcKeepRight=\"0\" in the vType"
                ),
            });
        }
        if leading > 1 && (free_to_change("lcSpeedGain") || free_to_change("lcKeepRight")) {
            out.push(Refusal {
                feature: "lane changes for speed gain and to keep right (SUMO's LC2013)".into(),
                element: format!(
                    "vehicle `{}` of type `{}` on `{route}`: {leading} lanes of `{e0}` lead to `{}`, and SUMO changes between them",
                    d.id, real.types[d.vtype].id, d.edges[1]
                ),
                fix: format!(
                    "{USE_SUMO} (lane changing comes with issue 8), or keep vehicles on their lane in SUMO too: lcSpeedGain=\"0\" lcKeepRight=\"0\" in the vType, as the study's route files do"
                ),
            });
        }
        if let Some(&l) = bad.first() {
            out.push(Refusal {
                feature: "lane changes a route needs".into(),
                element: format!(
                    "vehicle `{}` (departLane=\"{}\") may start on lane `{}`, which does not lead along `{route}` without a lane change",
                    d.id, d.lane, net.lanes[l].id
                ),
                fix: format!(
                    "{USE_SUMO} (lane changing comes with issue 8), or depart on a lane that leads to the next edge (departLane=\"best\")"
                ),
            });
        }
    }
    out
}
