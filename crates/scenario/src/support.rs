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
        m += &format!(
            "\n  and {} more (`greentime scenario show` lists them all)",
            refusals.len() - 5
        );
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
            let bytes = state.as_bytes();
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
                    let foes: Vec<String> = green_foes.iter().map(|&j| link_name(j)).collect();
                    out.push(Refusal {
                        feature: "permissive green (`g`) that must yield".into(),
                        element: format!(
                            "{} in phase `{}` (state \"{state}\") yields to {}, green at the same time",
                            link_name(ix),
                            p.name,
                            foes.join(", ")
                        ),
                        fix: format!(
                            "{USE_SUMO} (the native engine models protected movements only; yielding comes with issue 8), or give the movement its own protected phase"
                        ),
                    });
                }
            }
        }
    }
    out
}
