//! Right of way: every link of the net (lane → next lane of a path) with the links whose
//! approaching vehicles it must yield to, the foe internal lanes whose vehicles it treats as
//! leaders, and where those lanes cross its own internal lane. This is what SUMO derives when it
//! loads a net (`MSRightOfWayJunction::postloadInit`, `MSInternalJunction::postloadInit`,
//! `MSLink::setRequestInformation` and `recheckSetRequestInformation`): the `<request>` rows of
//! the junctions give the foes, the lane shapes the crossing points. The table is the static
//! part of yielding; `docs/engine.md` ("Yielding") says what the engine does with it.

use std::collections::HashMap;

use greentime_scenario::{LaneId, Net};

use crate::crossing::{conflict, radius, recheck};

/// Index of a link in [`RightOfWay::links`].
pub type LinkId = usize;

/// SUMO's `MSLink::NO_INTERSECTION`: the length behind a crossing that lies nowhere.
pub const NO_INTERSECTION_M: f64 = 10000.0;

/// How an internal lane meets a foe lane (SUMO's `ConflictFlag`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConflictKind {
    /// The lanes cross where their shapes intersect.
    Crossing,
    /// The shapes do not intersect: the foe never binds.
    NoIntersection,
    /// Both end on the same lane and come together before its start: the conflict begins
    /// where their shapes come within SUMO's `DIVERGENCE_MIN_WIDTH` of each other.
    Merge,
    /// Both end on the same lane but apart (SUMO's `CONFLICT_DUMMY_MERGE`): met at the end.
    DummyMerge,
    /// On the part of a split turn after its internal junction: every foe counts as met at
    /// the internal junction itself.
    AtInternalJunction,
}

/// A foe internal lane of a link that leaves an internal lane, with where the two meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    /// The foe internal lane.
    pub foe_lane: LaneId,
    /// Length of the link's internal lane beyond the start of the conflict area, m (SUMO's
    /// `lengthBehindCrossing`; see [`Conflict::behind_for_ego_m`]).
    pub behind_crossing_m: f64,
    /// Length of the conflict area along the link's internal lane, m.
    pub size_m: f64,
    /// How the lanes meet.
    pub kind: ConflictKind,
    /// The same two quantities seen from the foe lane (its exit link's entry for this lane),
    /// or `None` when the foe lane does not list this one.
    pub foe_behind_crossing_m: Option<f64>,
    /// The conflict area's length along the foe lane, m.
    pub foe_size_m: f64,
}

impl Conflict {
    /// The length behind the crossing that a vehicle on the link's internal lane (of length
    /// `lane_length_m`) measures to: after an internal junction, the whole lane (every foe is
    /// met at the internal junction).
    pub fn behind_for_ego_m(&self, lane_length_m: f64) -> f64 {
        match self.kind {
            ConflictKind::AtInternalJunction => lane_length_m,
            _ => self.behind_crossing_m,
        }
    }
}

/// One link: from a lane to the next lane of a path (an internal lane, or the lane after the
/// junction).
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The lane the link leaves.
    pub from: LaneId,
    /// The lane a vehicle is on next (the via lane, if any, else the target).
    pub next: LaneId,
    /// The normal or internal lane the connection ends on (SUMO's `myLane`).
    pub target: LaneId,
    /// The traffic-light link index, for signal-controlled links.
    pub tl_index: Option<usize>,
    /// The state of an uncontrolled link (`M` major, `m` minor, ...).
    pub state: u8,
    /// A turn that may enter and wait inside the junction (`cont`).
    pub cont: bool,
    /// The links whose approaching vehicles this one yields to.
    pub foe_links: Vec<LinkId>,
    /// For links that leave an internal lane: the foe lanes and their crossing points.
    pub conflicts: Vec<Conflict>,
    /// The link's length, m (its via lane's, or 0).
    pub length_m: f64,
    /// How far before the link a minor vehicle sees its foes, m.
    pub visibility_m: f64,
    /// SUMO's turn direction (`s`, `r`, `l`, ...).
    pub dir: u8,
    /// Radius of the turn for a link out of an internal lane, m (infinite when straight or to
    /// the right): a turning vehicle sweeps past a crossing by its sagitta.
    pub radius_m: f64,
}

impl Link {
    /// Out of an internal lane into another (the link at an internal junction).
    pub fn at_internal_junction(&self) -> bool {
        self.next != self.target
    }
}

/// Every link of a net, with its foes.
#[derive(Debug, Clone, PartialEq)]
pub struct RightOfWay {
    /// The links, in the net's connection order.
    pub links: Vec<Link>,
    /// For each internal lane, the lane before it.
    pub before: Vec<Option<LaneId>>,
    /// For each lane, the link leaving it (an internal lane has one).
    pub exit: Vec<Option<LinkId>>,
    /// For a link at an internal junction: the turn's entry link into the junction.
    pub entry_of_turn: Vec<Option<LinkId>>,
    /// For each internal lane: the link by which its turn entered the junction.
    pub entry_into: Vec<Option<LinkId>>,
    /// Links whose registered approaches someone reads: the foes of a link that yields, and
    /// the links out of the lanes that cross another's.
    pub watched: Vec<bool>,
    /// Each link's row of its junction's table: the links it yields to.
    yields_to: HashMap<LinkId, Vec<LinkId>>,
    by_lanes: HashMap<(LaneId, LaneId), LinkId>,
}

impl RightOfWay {
    /// The link from `from` to the next lane `next` of a path.
    pub fn link(&self, from: LaneId, next: LaneId) -> Option<LinkId> {
        self.by_lanes.get(&(from, next)).copied()
    }

    /// The right of way of `net`'s junctions; `permissive_tl` lists the traffic-light link
    /// indices that ever show a permissive green (`g`) that must yield.
    pub fn new(net: &Net, permissive_tl: &[usize]) -> RightOfWay {
        let mut links: Vec<Link> = net
            .connections
            .iter()
            .map(|c| Link {
                from: c.from,
                next: c.via.unwrap_or(c.to),
                target: c.to,
                tl_index: c.tl.as_ref().map(|(_, i)| *i),
                state: c.state.bytes().next().unwrap_or(b'M'),
                cont: false,
                foe_links: Vec::new(),
                conflicts: Vec::new(),
                length_m: c.via.map_or(0.0, |v| net.lanes[v].length_m),
                visibility_m: c.visibility_m,
                dir: c.dir.bytes().next().unwrap_or(b's'),
                radius_m: f64::INFINITY,
            })
            .collect();
        let by_lanes: HashMap<(LaneId, LaneId), LinkId> = links
            .iter()
            .enumerate()
            .map(|(i, l)| ((l.from, l.next), i))
            .collect();
        // the link leaving an internal lane (SUMO: its `getLinkCont()[0]`)
        let exit_of = |lane: LaneId| links.iter().position(|l| l.from == lane);
        let exit: Vec<Option<LinkId>> = (0..net.lanes.len()).map(exit_of).collect();
        // the lane before an internal lane (its single incoming lane)
        let mut before: Vec<Option<LaneId>> = vec![None; net.lanes.len()];
        for l in &links {
            if net.lanes[l.next].internal {
                before[l.next] = Some(l.from);
            }
        }
        let mut foe_lanes_of: Vec<(LinkId, LaneId, Vec<LaneId>)> = Vec::new();
        // signalised and priority junctions
        for j in &net.junctions {
            for (row, req) in j.requests.iter().enumerate() {
                let link = j.links[row];
                links[link].cont = req.cont;
                let mut foe_links = Vec::new();
                for (c, _) in req.response.iter().enumerate().filter(|(_, b)| **b) {
                    let Some(&foe) = j.links.get(c) else { continue };
                    foe_links.push(foe);
                    // a foe that waits at an internal junction: also its link from there
                    if let Some(e) = exit[links[foe].next]
                        && net.connections[e].via.is_some()
                    {
                        foe_links.push(e);
                    }
                }
                links[link].foe_links = foe_links;
                let mut foe_lanes = Vec::new();
                for (c, _) in req.foes.iter().enumerate().filter(|(_, b)| **b) {
                    let Some(&lane) = j.int_lanes.get(c) else {
                        continue;
                    };
                    foe_lanes.push(lane);
                    if req.response.get(c) == Some(&true)
                        && let Some(p) = before[lane]
                        && net.lanes[p].internal
                    {
                        foe_lanes.push(p);
                    }
                }
                let via = net.connections[link].via;
                if let (Some(via), false) = (via, req.cont)
                    && let Some(e) = exit[via]
                {
                    foe_lanes_of.push((e, via, foe_lanes));
                }
            }
        }
        // internal junctions: the turn waiting inside yields to the links crossing its path
        // that its entry link yields to (SUMO 1.28's `MSInternalJunction::postloadInit`)
        for ij in &net.internal_junctions {
            let Some(&special) = ij.inc_lanes.first() else {
                continue;
            };
            let Some(this) = exit[special] else { continue };
            let own_entry = before[special].and_then(|b| by_lanes.get(&(b, special)).copied());
            // the parent junction's row of a link, by its (entry) connection
            let row_of = |conn: usize| {
                net.junctions
                    .iter()
                    .find_map(|j| j.links.iter().position(|&l| l == conn).map(|r| (j, r)))
            };
            let Some((parent, own_row)) = own_entry.and_then(row_of) else {
                continue;
            };
            let response = &parent.requests[own_row].response;
            let yields_to = |conn: usize| {
                row_of(conn).is_some_and(|(j, r)| std::ptr::eq(j, parent) && response[r])
            };
            let mut foe_lanes: Vec<LaneId> = Vec::new();
            for &lane in &ij.int_lanes {
                match exit[lane].and_then(|e| net.connections[e].via) {
                    Some(second) => {
                        let entry = before[lane].and_then(|b| by_lanes.get(&(b, lane)).copied());
                        if entry.is_some_and(yields_to) {
                            foe_lanes.push(lane);
                        }
                        if !foe_lanes.contains(&second) {
                            foe_lanes.push(second);
                        }
                    }
                    None => {
                        if !foe_lanes.contains(&lane) {
                            foe_lanes.push(lane);
                        }
                    }
                }
            }
            let mut foe_links = Vec::new();
            for &inc in &ij.inc_lanes[1..] {
                for (c, l) in links.iter().enumerate().filter(|(_, l)| l.from == inc) {
                    if !yields_to(c) {
                        continue;
                    }
                    foe_links.push(c);
                    if let Some(e) = exit[l.next]
                        && net.connections[e].via.is_some()
                    {
                        foe_links.push(e);
                    }
                }
            }
            links[this].foe_links = foe_links;
            foe_lanes_of.push((this, special, foe_lanes.clone()));
            let second = links[this].next;
            if let Some(e) = exit[second] {
                foe_lanes_of.push((e, second, foe_lanes));
            }
        }
        for &(link, lane, ref foes) in &foe_lanes_of {
            let second_part = before[lane].is_some_and(|p| net.lanes[p].internal);
            let before_internal_junction = net.lanes[links[link].next].internal;
            links[link].conflicts = foes
                .iter()
                .map(|&foe| {
                    let same_target =
                        exit[foe].is_some_and(|e| links[e].target == links[link].target);
                    let foe_continues =
                        exit[foe].is_some_and(|e| net.lanes[links[e].next].internal);
                    conflict(
                        net,
                        lane,
                        foe,
                        second_part,
                        same_target && !before_internal_junction,
                        foe_continues,
                    )
                })
                .collect();
        }
        // each conflict as the foe lane sees it (its exit link's entry for this lane, or the
        // crossing recomputed along the foe lane: SUMO's `recheckSetRequestInformation`)
        for &(link, lane, _) in &foe_lanes_of {
            for k in 0..links[link].conflicts.len() {
                let c = links[link].conflicts[k];
                let listed = exit[c.foe_lane].and_then(|e| {
                    links[e]
                        .conflicts
                        .iter()
                        .find(|f| f.foe_lane == lane)
                        .copied()
                });
                let (behind, size) = match listed {
                    Some(f) => (Some(f.behind_crossing_m), f.size_m),
                    None if c.kind == ConflictKind::Crossing
                        || c.kind == ConflictKind::AtInternalJunction =>
                    {
                        recheck(net, lane, c.foe_lane, c.size_m)
                    }
                    None => (None, 0.0),
                };
                links[link].conflicts[k].foe_behind_crossing_m = behind;
                links[link].conflicts[k].foe_size_m = size;
            }
        }
        for link in &mut links {
            link.radius_m = radius(net, link, &before);
        }
        let mut yields_to = HashMap::new();
        for j in &net.junctions {
            for (row, req) in j.requests.iter().enumerate() {
                let to: Vec<LinkId> = req
                    .response
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| **b)
                    .filter_map(|(c, _)| j.links.get(c).copied())
                    .collect();
                yields_to.insert(j.links[row], to);
            }
        }
        let entry_of_turn = links
            .iter()
            .map(|l| {
                if !net.lanes[l.from].internal || !l.at_internal_junction() {
                    return None;
                }
                links.iter().position(|e| e.next == l.from)
            })
            .collect();
        let entry_into: Vec<Option<LinkId>> = (0..net.lanes.len())
            .map(|lane| {
                let mut l = lane;
                while let Some(b) = before[l] {
                    if !net.lanes[b].internal {
                        return by_lanes.get(&(b, l)).copied();
                    }
                    l = b;
                }
                None
            })
            .collect();
        let mut watched = vec![false; links.len()];
        for link in &links {
            // a link checks its foes' approaches only when it may be minor and is not `cont`
            let may_yield = !link.cont
                && match link.tl_index {
                    Some(ix) => permissive_tl.contains(&ix),
                    None => !link.state.is_ascii_uppercase(),
                };
            if may_yield {
                for &f in &link.foe_links {
                    watched[f] = true;
                }
            }
            for c in &link.conflicts {
                if let Some(e) = exit[c.foe_lane] {
                    watched[e] = true;
                }
            }
        }
        RightOfWay {
            links,
            before,
            exit,
            entry_of_turn,
            entry_into,
            watched,
            yields_to,
            by_lanes,
        }
    }

    /// Whether link `a` yields to link `b` by their junction's table.
    pub fn yields(&self, a: LinkId, b: LinkId) -> bool {
        self.yields_to.get(&a).is_some_and(|to| to.contains(&b))
    }

    /// The first normal lane before `lane` (itself if normal).
    pub fn normal_before(&self, net_internal: impl Fn(LaneId) -> bool, lane: LaneId) -> LaneId {
        let mut l = lane;
        while net_internal(l) {
            match self.before[l] {
                Some(b) => l = b,
                None => break,
            }
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Net {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/permissive/net.net.xml"
        );
        Net::from_file(std::path::Path::new(path)).unwrap()
    }

    /// The permissive left from the north (`N2C_1`, link 2): it enters the junction freely
    /// (`cont`), and at its internal junction (`:C_2_0` → `:C_12_0`) yields to the oncoming
    /// through movement from the south (link 7), not to the right turn beside it, which does
    /// not cross its path (SUMO checked: a right turner never delays the left turner).
    #[test]
    fn the_permissive_left_yields_at_its_internal_junction() {
        let net = fixture();
        let row = RightOfWay::new(&net, &[2, 5, 8, 11]);
        let lane = |id: &str| net.lane(id).unwrap();
        let entry = row.link(lane("N2C_1"), lane(":C_2_0")).unwrap();
        assert!(row.links[entry].cont);
        assert_eq!(row.links[entry].tl_index, Some(2));
        let inside = row.link(lane(":C_2_0"), lane(":C_12_0")).unwrap();
        assert_eq!(row.links[inside].state, b'm');
        let foes: Vec<(LaneId, LaneId)> = row.links[inside]
            .foe_links
            .iter()
            .map(|&f| (row.links[f].from, row.links[f].next))
            .collect();
        assert_eq!(foes, [(lane("S2C_0"), lane(":C_7_0"))]);
        // the oncoming through lane crosses the waiting lane near its end; the lanes from the
        // west cross nothing of it
        let c = |link: LinkId, foe: &str| {
            *row.links[link]
                .conflicts
                .iter()
                .find(|c| c.foe_lane == lane(foe))
                .unwrap()
        };
        // the waiting position lies before the oncoming lanes: the waiting lane crosses only the
        // lane from the east (red while the left has `g`)
        assert_eq!(c(inside, ":C_7_0").kind, ConflictKind::NoIntersection);
        let east = c(inside, ":C_4_0");
        assert_eq!(east.kind, ConflictKind::Crossing);
        let len = net.lanes[lane(":C_2_0")].length_m;
        assert!(
            east.behind_crossing_m > 0.0 && east.behind_crossing_m < len,
            "{east:?}"
        );
        // after the internal junction, every foe counts as met there
        let exit = row.link(lane(":C_12_0"), lane("C2E_1")).unwrap();
        let after = c(exit, ":C_7_0");
        assert_eq!(after.kind, ConflictKind::AtInternalJunction);
        let second = net.lanes[lane(":C_12_0")].length_m;
        assert_eq!(after.behind_for_ego_m(second), second);
        assert!(after.behind_crossing_m < second, "{after:?}");
        assert!(after.foe_behind_crossing_m.is_some(), "{after:?}");
        // the oncoming through movement's exit link treats the left turn's second part as a foe
        let through_exit = row.link(lane(":C_7_0"), lane("C2N_0")).unwrap();
        assert!(
            row.links[through_exit]
                .conflicts
                .iter()
                .any(|c| c.foe_lane == lane(":C_12_0") && c.kind == ConflictKind::Crossing)
        );
        // a protected movement yields to nobody
        let straight = row.link(lane("S2C_0"), lane(":C_7_0")).unwrap();
        assert!(
            row.links[straight]
                .foe_links
                .iter()
                .all(|&f| row.links[f].tl_index != Some(2))
        );
    }
}
