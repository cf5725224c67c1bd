//! Junction geometry SUMO derives from lane shapes when it loads a net: where two internal lanes
//! that leave the same incoming lane diverge (`MSLink::computeDistToDivergence` and the
//! same-source conflicts of `MSLink::setRequestInformation`). Until a vehicle's back passes that
//! point, SUMO treats it as a leader for vehicles heading into the sibling lane.

use greentime_scenario::{LaneId, Net};

/// SUMO's `DIVERGENCE_MIN_WIDTH`.
pub(crate) const DIVERGENCE_MIN_WIDTH_M: f64 = 2.5;

/// A sibling internal lane of an internal lane `I` (both entered from the same incoming lane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sibling {
    /// The sibling internal lane `S`.
    pub lane: LaneId,
    /// Length of `I` beyond the point where the two lanes separate (SUMO's
    /// `lengthBehindCrossing`): a vehicle on `I` closer than this to `I`'s end has diverged.
    pub behind_divergence_m: f64,
    /// Position on `S` (from its start) that a foe's back must pass to stop counting as a leader.
    pub foe_diverged_at_m: f64,
}

pub(crate) type Pt = (f64, f64);

pub(crate) fn seg_len(a: Pt, b: Pt) -> f64 {
    (b.0 - a.0).hypot(b.1 - a.1)
}

pub(crate) fn poly_len(p: &[Pt]) -> f64 {
    p.windows(2).map(|w| seg_len(w[0], w[1])).sum()
}

/// Offset along segment a→b of the point nearest to `p`, clamped to the segment.
fn nearest_offset(a: Pt, b: Pt, p: Pt) -> f64 {
    let l = seg_len(a, b);
    if l == 0.0 {
        return 0.0;
    }
    let u = ((p.0 - a.0) * (b.0 - a.0) + (p.1 - a.1) * (b.1 - a.1)) / l;
    u.clamp(0.0, l)
}

fn position_at(poly: &[Pt], offset: f64) -> Pt {
    let mut seen = 0.0;
    for w in poly.windows(2) {
        let l = seg_len(w[0], w[1]);
        if seen + l > offset {
            let f = (offset - seen) / l;
            return (
                w[0].0 + (w[1].0 - w[0].0) * f,
                w[0].1 + (w[1].1 - w[0].1) * f,
            );
        }
        seen += l;
    }
    *poly.last().expect("shapes have two points")
}

/// Distance from `p` to the polyline (`PositionVector::distance2D`).
fn distance(poly: &[Pt], p: Pt) -> f64 {
    let (mut best, mut best_offset, mut seen) = (f64::INFINITY, 0.0, 0.0);
    for w in poly.windows(2) {
        let (a, b) = (w[0], w[1]);
        let l = seg_len(a, b);
        let u = nearest_offset(a, b, p);
        let q = if l > 0.0 {
            (a.0 + (b.0 - a.0) * (u / l), a.1 + (b.1 - a.1) * (u / l))
        } else {
            a
        };
        let d = seg_len(q, p);
        if d < best {
            best = d;
            best_offset = u + seen;
        }
        seen += l;
    }
    seg_len(position_at(poly, best_offset), p)
}

/// Length along the last part of `poly` over which it stays farther than `min_dist` from the other
/// lane (`dist[i]` = distance of poly's point i to the other lane).
fn length_behind_divergence(poly: &[Pt], dist: &[f64], min_dist: f64) -> f64 {
    let mut total = 0.0;
    for j in (0..poly.len() - 1).rev() {
        let l = seg_len(poly[j], poly[j + 1]);
        if dist[j] > min_dist {
            total += l;
        } else {
            total += l - (min_dist - dist[j]) * l / (dist[j + 1] - dist[j]);
            break;
        }
    }
    total
}

/// `computeDistToDivergence` for two lanes from the same source.
pub(crate) fn dist_to_divergence(l: &[Pt], s: &[Pt], l_len: f64, s_len: f64, min_dist: f64) -> f64 {
    let (mut behind_s, mut behind_l) = (0.0, 0.0);
    let (l_end, s_end) = (*l.last().expect("shape"), *s.last().expect("shape"));
    if seg_len(l_end, s_end) > min_dist {
        let dl: Vec<f64> = l.iter().map(|&p| distance(s, p)).collect();
        let ds: Vec<f64> = s.iter().map(|&p| distance(l, p)).collect();
        if ds[ds.len() - 1] > min_dist && dl[dl.len() - 1] > min_dist {
            behind_s = length_behind_divergence(s, &ds, min_dist);
            behind_l = length_behind_divergence(l, &dl, min_dist);
        }
    }
    let (d1, d2) = (s_len - behind_s, l_len - behind_l);
    d1.max(d2).min(poly_len(s)).min(poly_len(l))
}

/// For every internal lane, its siblings (other internal lanes entered from the same lane whose
/// shapes start close together).
pub fn siblings(net: &Net) -> Vec<Vec<Sibling>> {
    let mut out = vec![Vec::new(); net.lanes.len()];
    // "length behind crossing" of lane i with respect to sibling j, in lane i's length units
    let lbc = |i: LaneId, j: LaneId| -> Option<f64> {
        let (a, b) = (&net.lanes[i], &net.lanes[j]);
        let min_dist = DIVERGENCE_MIN_WIDTH_M.min(0.5 * (a.width_m + b.width_m));
        if seg_len(a.shape[0], b.shape[0]) >= min_dist {
            return None;
        }
        let dtd = dist_to_divergence(&a.shape, &b.shape, a.length_m, b.length_m, min_dist);
        Some(if a.length_m == b.length_m && a.edge == b.edge {
            a.length_m - dtd
        } else {
            let geometry_factor = poly_len(&a.shape).max(0.1) / a.length_m;
            (a.length_m - dtd / geometry_factor).max(0.0)
        })
    };
    for from in 0..net.lanes.len() {
        if net.lanes[from].internal {
            continue;
        }
        let vias: Vec<LaneId> = net
            .connections
            .iter()
            .filter(|c| c.from == from)
            .filter_map(|c| c.via)
            .collect();
        for &i in &vias {
            for &j in &vias {
                if i == j {
                    continue;
                }
                if let (Some(lbc_ij), Some(lbc_ji)) = (lbc(i, j), lbc(j, i)) {
                    out[i].push(Sibling {
                        lane: j,
                        behind_divergence_m: lbc_ij,
                        foe_diverged_at_m: net.lanes[j].length_m - lbc_ji,
                    });
                }
                if let Some((cont, to_i, to_cont)) = sibling_continuation(net, i, j) {
                    out[i].push(to_cont);
                    out[cont].push(to_i);
                }
            }
        }
    }
    out
}

/// SUMO's `CONFLICT_SIBLING_CONTINUATION` (`MSLink::setRequestInformation` and
/// `recheckSetRequestInformation`): when the sibling `s` of internal lane `l` is the first part of
/// a turn split at an internal junction and the second part `c` starts within `minDist` of `l`,
/// a vehicle on `c` may still overlap `l` (a left turner waiting just past the point where it left
/// the through lane), so `l` and `c` are each other's same-source foes over the length the two
/// paths can share. Returns `c` and the entries for `l`'s and `c`'s lists.
fn sibling_continuation(net: &Net, l: LaneId, s: LaneId) -> Option<(LaneId, Sibling, Sibling)> {
    let (a, b) = (&net.lanes[l], &net.lanes[s]);
    let min_dist = DIVERGENCE_MIN_WIDTH_M.min(0.5 * (a.width_m + b.width_m));
    if seg_len(a.shape[0], b.shape[0]) >= min_dist {
        return None;
    }
    let cont = net.connections.iter().find(|c| c.from == s)?.via?;
    let c = &net.lanes[cont];
    if !c.internal || distance(&a.shape, c.shape[0]) >= min_dist {
        return None;
    }
    let max_common_m = a.length_m.min(b.length_m + c.length_m);
    let lbc_l = (a.length_m - max_common_m).max(0.0);
    let to_divergence_m = a.length_m - lbc_l;
    let lbc_c = c
        .length_m
        .min((b.length_m + c.length_m - to_divergence_m).max(0.0));
    let for_l = Sibling {
        lane: cont,
        behind_divergence_m: lbc_l,
        foe_diverged_at_m: c.length_m - lbc_c,
    };
    let for_c = Sibling {
        lane: l,
        behind_divergence_m: lbc_c,
        foe_diverged_at_m: a.length_m - lbc_l,
    };
    Some((cont, for_c, for_l))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values SUMO 1.28 reproduces (checked against `sumo` trajectories to 5e-11).
    #[test]
    fn divergence_of_the_test_junction() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/small/small.net.xml"
        );
        let net = Net::from_file(std::path::Path::new(path)).unwrap();
        let sib = siblings(&net);
        let right = net.lane(":C_7_0").unwrap();
        let through = net.lane(":C_8_0").unwrap();
        let s = sib[right].iter().find(|s| s.lane == through).unwrap();
        assert!(
            (s.behind_divergence_m - 3.233_804_969_940).abs() < 1e-9,
            "{s:?}"
        );
        assert!(
            (s.foe_diverged_at_m - 5.797_102_519_517).abs() < 1e-9,
            "{s:?}"
        );
        let s = sib[through].iter().find(|s| s.lane == right).unwrap();
        assert!(
            (s.behind_divergence_m - 27.802_897_480_483).abs() < 1e-9,
            "{s:?}"
        );
        assert!(
            (s.foe_diverged_at_m - 5.796_195_030_060).abs() < 1e-9,
            "{s:?}"
        );
        // lanes of a single-connection approach have no siblings
        assert!(sib[net.lane(":C_11_0").unwrap()].is_empty());
    }
}
