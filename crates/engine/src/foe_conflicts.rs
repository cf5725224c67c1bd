//! The static part of SUMO's `MSLink::getLeaderInfo`, worked out once per link when the engine
//! is built: for each link out of an internal lane, the foe lanes that can hold its junction
//! leaders (those that intersect it and leave the junction by a link), with what the search
//! derives from the geometry and the table alone. `crate::junction_leaders` reads it every step.

use greentime_scenario::LaneId;

use crate::lane::LaneState;
use crate::right_of_way::{ConflictKind, LinkId, NO_INTERSECTION_M, RightOfWay};

/// A foe lane of a link, with the quantities of the leader search that never change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FoeConflict {
    /// The foe internal lane.
    pub(crate) foe_lane: LaneId,
    /// The link out of the foe lane.
    pub(crate) foe_exit: LinkId,
    /// The length of the foe lane, m.
    pub(crate) foe_len_m: f64,
    /// The length the ego measures to behind the crossing (`Conflict::behind_for_ego_m`), m.
    pub(crate) behind_for_ego_m: f64,
    /// From the foe lane's end back to the crossing, m.
    pub(crate) foe_dist_to_crossing_m: f64,
    /// The conflict area's length along the ego's lane and along the foe's (0 for the same
    /// target or the same source), m.
    pub(crate) crossing_w_m: f64,
    pub(crate) foe_crossing_w_m: f64,
    pub(crate) same_target: bool,
    pub(crate) same_source: bool,
    /// The foe continues into a second part of its turn, and the ego's link is not at an
    /// internal junction nor after one.
    pub(crate) cont_lane: bool,
    /// With `cont_lane`: the two turns' entry links, when they enter from different lanes
    /// (both green, the foe is ignored unless in the way).
    pub(crate) cont_entries: Option<(LinkId, LinkId)>,
    pub(crate) dummy_merge: bool,
    /// The foe's exit link is at an internal junction.
    pub(crate) foe_exit_at_internal_junction: bool,
}

/// For every link of `row`, its foe conflicts in the order of `Link::conflicts`.
pub(crate) fn foe_conflicts(row: &RightOfWay, lanes: &[LaneState]) -> Vec<Vec<FoeConflict>> {
    row.links
        .iter()
        .map(|link| {
            let lane = link.from;
            let lane_len = lanes[lane].length_m;
            let after_internal_junction = row.before[lane].is_some_and(|b| lanes[b].internal);
            link.conflicts
                .iter()
                .filter(|c| c.kind != ConflictKind::NoIntersection)
                .filter_map(|c| {
                    let foe_lane = c.foe_lane;
                    let foe_exit = row.exit[foe_lane]?;
                    let foe_exit_link = &row.links[foe_exit];
                    let foe_len_m = lanes[foe_lane].length_m;
                    let same_target = link.target == foe_exit_link.target
                        && !link.at_internal_junction()
                        && !foe_exit_link.at_internal_junction();
                    let same_source =
                        row.before[lane].is_some() && row.before[lane] == row.before[foe_lane];
                    let (crossing_w_m, foe_crossing_w_m) = if same_target || same_source {
                        (0.0, 0.0)
                    } else {
                        (c.size_m, c.foe_size_m)
                    };
                    let cont_lane = lanes[foe_exit_link.next].internal
                        && !(link.at_internal_junction() || after_internal_junction);
                    let cont_entries = match (row.entry_into[lane], row.entry_into[foe_lane]) {
                        (Some(a), Some(b))
                            if cont_lane && row.links[a].from != row.links[b].from =>
                        {
                            Some((a, b))
                        }
                        _ => None,
                    };
                    Some(FoeConflict {
                        foe_lane,
                        foe_exit,
                        foe_len_m,
                        behind_for_ego_m: c.behind_for_ego_m(lane_len),
                        foe_dist_to_crossing_m: foe_len_m
                            - c.foe_behind_crossing_m.unwrap_or(-NO_INTERSECTION_M),
                        crossing_w_m,
                        foe_crossing_w_m,
                        same_target,
                        same_source,
                        cont_lane,
                        cont_entries,
                        dummy_merge: c.kind == ConflictKind::DummyMerge,
                        foe_exit_at_internal_junction: foe_exit_link.at_internal_junction(),
                    })
                })
                .collect()
        })
        .collect()
}
