//! What is legal in a scenario but probably not meant: greens for links whose paths cross,
//! movements no phase serves, no yellow. Each warning names the file and the element.

use super::{Link, Movement};
use crate::file::ScenarioFile;
use crate::net::Net;
use crate::plan::Phase;

/// The scenario's warnings; `origin` names the scenario file, `net_origin` the net.
pub(super) fn warnings(
    file: &ScenarioFile,
    origin: &str,
    net: &Net,
    net_origin: &str,
    links: &[Link],
    phases: &[Phase],
    movements: &[Movement],
) -> Vec<String> {
    let mut warnings = Vec::new();
    let link_name = |ix: usize| {
        links
            .iter()
            .find(|(i, _, _)| *i == ix)
            .map(|&(_, from, to)| format!("{ix} ({} → {})", net.lanes[from].id, net.lanes[to].edge))
            .unwrap_or_else(|| ix.to_string())
    };
    let green = |state: &str, ix: usize| matches!(state.as_bytes().get(ix), Some(b'G' | b'g'));
    let foes = net.tl_link_foes(&file.traffic_light);
    for (i, p) in phases.iter().enumerate() {
        let crossing: Vec<String> = foes
            .iter()
            .filter(|(a, b)| {
                // a permissive green that yields to the other is SUMO's way of serving
                // both, not a crossing
                let yields = |x: usize, y: usize| {
                    p.green.as_bytes().get(x) == Some(&b'g')
                        && net.tl_link_conflicts(&file.traffic_light, x).1.contains(&y)
                };
                green(&p.green, *a) && green(&p.green, *b) && !yields(*a, *b) && !yields(*b, *a)
            })
            .map(|&(a, b)| format!("{} and {}", link_name(a), link_name(b)))
            .collect();
        if !crossing.is_empty() {
            let more = crossing.len().saturating_sub(4);
            let mut listed = crossing[..crossing.len().min(4)].join(", ");
            if more > 0 {
                listed += &format!(" and {more} more pairs");
            }
            warnings.push(format!(
                "{origin}: phases[{i}] `{}` gives green to links whose paths cross (foes in the junction's <request> rows of {net_origin}): {}; the simulated vehicles may drive through each other; serve them in separate phases",
                p.name,
                listed
            ));
        }
    }
    for m in movements {
        let unserved: Vec<String> = m
            .paths
            .iter()
            .filter_map(|path| net.link_index(path[0], &m.to_edge, &file.traffic_light))
            .filter(|&ix| !phases.iter().any(|p| green(&p.green, ix)))
            .map(link_name)
            .collect();
        if !unserved.is_empty() {
            warnings.push(format!(
                "{origin}: movements.{} never gets a green: no phase has `G` or `g` for link {}; its vehicles will only queue",
                m.name,
                unserved.join(", link ")
            ));
        }
    }
    if file.yellow_s == 0 {
        warnings.push(format!(
            "{origin}: field `yellow_s`: 0 s: every green turns red at once, with no yellow; expected the usual 3 to 5 s"
        ));
    }
    warnings
}
