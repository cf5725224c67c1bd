//! Routes for `<trip>`s and `<flow from= to=>`: the fastest path over the net's connections at
//! free-flow speed (SUMO's default router, Dijkstra on travel times, with its 1.5-s penalty
//! for minor links at unsignalised junctions). SUMO routes such vehicles at their departure
//! with traffic-dependent weights; wherever there is only one path between the two edges — at
//! a single junction — the route is the same.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::net::Net;

/// SUMO's `--weights.minor-penalty`, s.
const MINOR_PENALTY_S: f64 = 1.5;

/// Travel time of an edge at its speed limit, s.
fn edge_time_s(net: &Net, edge: usize) -> f64 {
    let e = &net.edges[edge];
    e.lanes
        .iter()
        .map(|&l| net.lanes[l].length_m / net.lanes[l].speed_mps)
        .fold(f64::INFINITY, f64::min)
}

/// The fastest route from edge `from` to edge `to` through the edges `via` in order, as edge
/// ids; `None` when there is none.
pub fn route(net: &Net, from: &str, to: &str, via: &[String]) -> Option<Vec<String>> {
    let index: HashMap<&str, usize> = net
        .edges
        .iter()
        .enumerate()
        .map(|(i, e)| (e.id.as_str(), i))
        .collect();
    // edge → (next edge, time through the junction)
    let mut next: Vec<Vec<(usize, f64)>> = vec![Vec::new(); net.edges.len()];
    for c in &net.connections {
        let (f, t) = (&net.lanes[c.from], &net.lanes[c.to]);
        if f.internal || t.internal {
            continue;
        }
        let (Some(&fi), Some(&ti)) = (index.get(f.edge.as_str()), index.get(t.edge.as_str()))
        else {
            continue;
        };
        let mut cost = c
            .via
            .map_or(0.0, |v| net.lanes[v].length_m / net.lanes[v].speed_mps);
        if c.tl.is_none() && c.is_minor() {
            cost += MINOR_PENALTY_S;
        }
        match next[fi].iter_mut().find(|(e, _)| *e == ti) {
            Some((_, best)) => *best = best.min(cost),
            None => next[fi].push((ti, cost)),
        }
    }
    let mut stops = vec![*index.get(from)?];
    for v in via {
        stops.push(*index.get(v.as_str())?);
    }
    stops.push(*index.get(to)?);
    let mut out = vec![stops[0]];
    for w in stops.windows(2) {
        let leg = shortest(net, &next, w[0], w[1])?;
        out.extend_from_slice(&leg[1..]);
    }
    Some(out.into_iter().map(|e| net.edges[e].id.clone()).collect())
}

/// Dijkstra from `a` to `b` (costs counted from the end of `a`).
fn shortest(net: &Net, next: &[Vec<(usize, f64)>], a: usize, b: usize) -> Option<Vec<usize>> {
    if a == b {
        return Some(vec![a]);
    }
    let mut dist = vec![f64::INFINITY; next.len()];
    let mut prev = vec![usize::MAX; next.len()];
    let mut heap = BinaryHeap::new();
    dist[a] = 0.0;
    // costs as ordered bits: non-negative floats order like their bit patterns
    heap.push(Reverse((0u64, a)));
    while let Some(Reverse((bits, e))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[e] {
            continue;
        }
        if e == b {
            break;
        }
        for &(n, junction_s) in &next[e] {
            let nd = d + junction_s + edge_time_s(net, n);
            if nd < dist[n] {
                dist[n] = nd;
                prev[n] = e;
                heap.push(Reverse((nd.to_bits(), n)));
            }
        }
    }
    if !dist[b].is_finite() {
        return None;
    }
    let mut path = vec![b];
    while *path.last().expect("non-empty") != a {
        path.push(prev[*path.last().expect("non-empty")]);
    }
    path.reverse();
    Some(path)
}
