//! Where internal lanes cross (SUMO's `MSLink::setRequestInformation` and
//! `recheckSetRequestInformation`): the intersections of their shapes, the length of the
//! conflict area from the crossing angle, and a turn's radius, for [`crate::right_of_way`].

use greentime_scenario::{LaneId, Net};

use crate::junction::{DIVERGENCE_MIN_WIDTH_M, Pt, seg_len};
use crate::right_of_way::{Conflict, ConflictKind, Link, NO_INTERSECTION_M};

/// `MSLink`'s turn radius: the turn's length inside the junction over its change of heading.
pub(crate) fn radius(net: &Net, link: &Link, before: &[Option<LaneId>]) -> f64 {
    let from = &net.lanes[link.from];
    if !from.internal || link.dir == b's' || link.dir == b'r' {
        return f64::INFINITY;
    }
    let mut normal = link.from;
    while net.lanes[normal].internal {
        match before[normal] {
            Some(b) => normal = b,
            None => return f64::INFINITY,
        }
    }
    let heading = |a: Pt, b: Pt| (b.1 - a.1).atan2(b.0 - a.0);
    let p = &net.lanes[normal].shape;
    let q = &net.lanes[link.target].shape;
    let (a1, a2) = (heading(p[p.len() - 2], p[p.len() - 1]), heading(q[0], q[1]));
    let mut d = a2 - a1;
    while d > std::f64::consts::PI {
        d -= 2.0 * std::f64::consts::PI;
    }
    while d <= -std::f64::consts::PI {
        d += 2.0 * std::f64::consts::PI;
    }
    let angle = d.abs();
    if angle <= 0.0 {
        return f64::INFINITY;
    }
    let mut length = crate::junction::poly_len(&from.shape);
    match before[link.from] {
        Some(b) if net.lanes[b].internal => {
            length += crate::junction::poly_len(&net.lanes[b].shape)
        }
        _ if link.at_internal_junction() => {
            length += crate::junction::poly_len(&net.lanes[link.next].shape)
        }
        _ => {}
    }
    length / angle
}

/// Positions along `a` (from its start) where `b` crosses it (`intersectsAtLengths2D`).
fn crossings_along(a: &[Pt], b: &[Pt]) -> Vec<f64> {
    let mut out = Vec::new();
    for w in b.windows(2) {
        let mut pos = 0.0;
        for s in a.windows(2) {
            if let Some(mu) = segment_crossing(s[0], s[1], w[0], w[1]) {
                let x = (
                    s[0].0 + mu * (s[1].0 - s[0].0),
                    s[0].1 + mu * (s[1].1 - s[0].1),
                );
                out.push(seg_len(x, s[0]) + pos);
            }
            pos += seg_len(s[0], s[1]);
        }
    }
    out
}

/// Where segment p11–p12 meets p21–p22, as a fraction of the first (SUMO's
/// `PositionVector::intersects` without tolerance; collinear overlaps count at their middle).
fn segment_crossing(p11: Pt, p12: Pt, p21: Pt, p22: Pt) -> Option<f64> {
    let eps = f64::EPSILON;
    let den = (p22.1 - p21.1) * (p12.0 - p11.0) - (p22.0 - p21.0) * (p12.1 - p11.1);
    let num_a = (p22.0 - p21.0) * (p11.1 - p21.1) - (p22.1 - p21.1) * (p11.0 - p21.0);
    let num_b = (p12.0 - p11.0) * (p11.1 - p21.1) - (p12.1 - p11.1) * (p11.0 - p21.0);
    if num_a.abs() < eps && num_b.abs() < eps && den.abs() < eps {
        // coincident lines: the middle of the overlap, if any
        let by_x = p11.0 != p12.0;
        let pick = |p: Pt| if by_x { p.0 } else { p.1 };
        let (a1, a2) = (pick(p11).min(pick(p12)), pick(p11).max(pick(p12)));
        let (a3, a4) = (pick(p21).min(pick(p22)), pick(p21).max(pick(p22)));
        let mut a = None;
        if a1 <= a3 && a3 <= a2 {
            a = Some(if a4 < a2 {
                (a3 + a4) / 2.0
            } else {
                (a2 + a3) / 2.0
            });
        }
        if a3 <= a1 && a1 <= a4 {
            a = Some(if a2 < a4 {
                (a1 + a2) / 2.0
            } else {
                (a1 + a4) / 2.0
            });
        }
        let span = pick(p12) - pick(p11);
        return a.map(|a| {
            if span == 0.0 {
                0.0
            } else {
                (a - pick(p11)) / span
            }
        });
    }
    if den.abs() < eps {
        return None;
    }
    let mu_a = num_a / den;
    if (p12.0 - p22.0).abs() < eps && (p12.1 - p22.1).abs() < eps {
        return Some(1.0);
    }
    let mu_b = num_b / den;
    if !(0.0..=1.0).contains(&mu_a) || !(0.0..=1.0).contains(&mu_b) {
        return None;
    }
    Some(mu_a)
}

/// The direction of `shape` at `offset`, in navigation degrees (0 = north, clockwise).
fn heading_deg(shape: &[Pt], offset: f64) -> f64 {
    let mut seen = 0.0;
    let mut seg = (shape[shape.len() - 2], shape[shape.len() - 1]);
    for w in shape.windows(2) {
        let l = seg_len(w[0], w[1]);
        if seen + l > offset {
            seg = (w[0], w[1]);
            break;
        }
        seen += l;
    }
    let rad = (seg.1.1 - seg.0.1).atan2(seg.1.0 - seg.0.0);
    (90.0 - rad.to_degrees()).rem_euclid(360.0)
}

/// The smaller angle between two headings, degrees.
fn angle_between_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// SUMO's width factor of a crossing at `angle_deg`: a shallow crossing is longer.
fn width_factor(angle_deg: f64) -> f64 {
    1.0 / angle_deg.to_radians().sin().max(0.2) * 2.0 - 1.0
}

/// How the internal lane `lane` meets `foe` (`setRequestInformation`'s crossing points).
/// `merging`: both lead onto the same lane and `lane` does not end at an internal junction;
/// `foe_continues`: `foe` is the first part of a turn split at an internal junction.
pub(crate) fn conflict(
    net: &Net,
    lane: LaneId,
    foe: LaneId,
    second_part: bool,
    merging: bool,
    foe_continues: bool,
) -> Conflict {
    let (l, f) = (&net.lanes[lane], &net.lanes[foe]);
    let none = |kind| Conflict {
        foe_lane: foe,
        behind_crossing_m: l.length_m + NO_INTERSECTION_M,
        size_m: f.width_m,
        kind,
        foe_behind_crossing_m: None,
        foe_size_m: 0.0,
    };
    // SUMO's `contIntersect`: a foe that goes on into a second part and crosses this lane is
    // a crossing, not a merge
    if merging && (!foe_continues || crossings_along(&l.shape, &f.shape).is_empty()) {
        let min_dist = DIVERGENCE_MIN_WIDTH_M.min(0.5 * (l.width_m + f.width_m));
        let (l_end, f_end) = (l.shape[l.shape.len() - 1], f.shape[f.shape.len() - 1]);
        if seg_len(l_end, f_end) >= min_dist {
            return Conflict {
                behind_crossing_m: 0.0,
                ..none(ConflictKind::DummyMerge)
            };
        }
        // where the two come within `min_dist` of each other, found from their ends backwards
        let reversed = |p: &[Pt]| p.iter().rev().copied().collect::<Vec<Pt>>();
        let (rl, rf) = (reversed(&l.shape), reversed(&f.shape));
        let to_divergence =
            crate::junction::dist_to_divergence(&rl, &rf, l.length_m, f.length_m, min_dist);
        let geometry_factor = crate::junction::poly_len(&l.shape).max(0.1) / l.length_m;
        return Conflict {
            behind_crossing_m: to_divergence / geometry_factor,
            ..none(ConflictKind::Merge)
        };
    }
    let mut along = crossings_along(&l.shape, &f.shape);
    if along.is_empty() {
        return none(ConflictKind::NoIntersection);
    }
    along.sort_by(f64::total_cmp);
    let mut along_foe = crossings_along(&f.shape, &l.shape);
    along_foe.sort_by(f64::total_cmp);
    let at = *along.last().expect("non-empty");
    let at_foe = along_foe.last().copied().unwrap_or(0.0);
    let angle = angle_between_deg(heading_deg(&l.shape, at), heading_deg(&f.shape, at_foe));
    let size_m = (f.width_m * width_factor(angle)).min(l.length_m);
    let geometry_factor = crate::junction::poly_len(&l.shape).max(0.1) / l.length_m;
    let x = (at - size_m / 2.0).max(0.0) / geometry_factor;
    Conflict {
        foe_lane: foe,
        behind_crossing_m: l.length_m - x,
        size_m,
        kind: if second_part {
            ConflictKind::AtInternalJunction
        } else {
            ConflictKind::Crossing
        },
        foe_behind_crossing_m: None,
        foe_size_m: 0.0,
    }
}

/// The crossing seen from the foe lane when the foe's own exit link does not list `lane`
/// (`recheckSetRequestInformation`): (length of `foe` behind the crossing, conflict size).
pub(crate) fn recheck(net: &Net, lane: LaneId, foe: LaneId, size_m: f64) -> (Option<f64>, f64) {
    let (l, f) = (&net.lanes[lane], &net.lanes[foe]);
    let mut along = crossings_along(&f.shape, &l.shape);
    if along.is_empty() {
        return (None, 0.0);
    }
    along.sort_by(f64::total_cmp);
    let size2 = l.width_m * (size_m / f.width_m);
    let x = (along.last().expect("non-empty") - size2 / 2.0).max(0.0);
    (Some(f.length_m - x), size2)
}
