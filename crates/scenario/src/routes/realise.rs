//! One run's vehicles from the route files: each element's random draws (flow departures,
//! distributions, random lanes and positions) from its own stream of the run's seed.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::depart::{DepartLane, DepartPos};
use super::flows::departures_ms;
use super::{Common, Departure, Item, MAX_VEHICLES, Realisation, RouteRef, RouteSet, TypeRef};
use crate::error::ScenarioError;
use crate::net::Net;

/// Draws an index with the given weights (SUMO's `RandomDistributor::get`).
fn pick(weights: &[f64], rng: &mut Pcg64Mcg) -> usize {
    let total: f64 = weights.iter().sum();
    let mut x = rng.random::<f64>() * total;
    for (i, &w) in weights.iter().enumerate() {
        if x < w {
            return i;
        }
        x -= w;
    }
    weights.len() - 1
}

impl RouteSet {
    /// The vehicles of the run with `seed` over [`begin_s`, `end_s`): random flows,
    /// distributions, random lanes and positions drawn from the seed's streams.
    pub fn realise(
        &self,
        net: &Net,
        seed: u64,
        begin_s: u32,
        end_s: u32,
    ) -> Result<Realisation, ScenarioError> {
        let (begin_ms, end_ms) = (u64::from(begin_s) * 1000, u64::from(end_s) * 1000);
        // a stream per element, so that an element's vehicles do not depend on the others' nor
        // on the run's end (a shorter run is the start of a longer one)
        let stream = |kind: u64, order: usize| {
            Pcg64Mcg::seed_from_u64(crate::mix_seed(crate::mix_seed(seed, kind), order as u64))
        };
        // (due step, flows after file vehicles, item order, vehicle)
        let mut out: Vec<(u64, u8, usize, Departure)> = Vec::new();
        let too_many = || ScenarioError::Option {
            option: "--routes".into(),
            message: format!(
                "the route files make more than {MAX_VEHICLES} vehicles in [{begin_s}, {end_s}) s; shorten the horizon or thin the demand"
            ),
        };
        for (order, item) in self.items.iter().enumerate() {
            match item {
                Item::Vehicle { common, depart_ms } => {
                    if *depart_ms < begin_ms || *depart_ms >= end_ms {
                        continue;
                    }
                    if out.len() >= MAX_VEHICLES {
                        return Err(too_many());
                    }
                    let mut draw_rng = stream(5, order);
                    let d = self.draw(net, common, common.id.clone(), *depart_ms, &mut draw_rng);
                    out.push((depart_ms.div_ceil(1000), 0, order, d));
                }
                Item::Flow { common, timing } => {
                    let cap = MAX_VEHICLES - out.len();
                    let mut draw_rng = stream(5, order);
                    let times = departures_ms(timing, begin_ms, end_ms, cap, &mut stream(4, order))
                        .ok_or_else(too_many)?;
                    for (k, ms) in times.into_iter().enumerate() {
                        let d =
                            self.draw(net, common, format!("{}.{k}", common.id), ms, &mut draw_rng);
                        out.push((ms.div_ceil(1000), 1, order, d));
                    }
                }
            }
        }
        out.sort_by_key(|(step, kind, order, _)| (*step, *kind, *order));
        Ok(Realisation {
            types: self.types.clone(),
            departures: out.into_iter().map(|(_, _, _, d)| d).collect(),
        })
    }

    /// One vehicle: its type and route drawn, random lanes and positions resolved.
    fn draw(
        &self,
        net: &Net,
        c: &Common,
        id: String,
        depart_ms: u64,
        rng: &mut Pcg64Mcg,
    ) -> Departure {
        let vtype = match &c.vtype {
            TypeRef::One(t) => *t,
            TypeRef::Dist(types, w) => types[pick(w, rng)],
        };
        let edges = match &c.route {
            RouteRef::Edges(e) => e.clone(),
            RouteRef::Dist(list, w) => list[pick(w, rng)].clone(),
        };
        let first = net.edge(&edges[0]);
        let vclass = &self.types[vtype].vclass;
        let lane = match c.lane {
            DepartLane::Random => {
                let allowed: Vec<usize> = first
                    .map(|e| {
                        e.lanes
                            .iter()
                            .filter(|&&l| net.lanes[l].allows(vclass))
                            .map(|&l| net.lanes[l].index)
                            .collect()
                    })
                    .unwrap_or_default();
                if allowed.is_empty() {
                    DepartLane::Random
                } else {
                    DepartLane::Index(allowed[rng.random_range(0..allowed.len())])
                }
            }
            other => other,
        };
        let pos = match c.pos {
            DepartPos::Random => {
                let len = first.map_or(0.0, |e| net.lanes[e.lanes[0]].length_m);
                DepartPos::At((rng.random::<f64>() * len * 10_000.0).round() / 10_000.0)
            }
            other => other,
        };
        Departure {
            id,
            depart_ms,
            vtype,
            edges,
            lane,
            pos,
            speed: c.speed,
            speed_factor: c.speed_factor,
        }
    }
}
