//! What a `<vehicle>`, `<trip>` or `<flow>` shares: its type, its route (named, inline, or
//! routed from `from`/`to`/`via`) and its departure attributes, with the refusals of the
//! attributes the native engine does not model.

use std::sync::Arc;

use super::depart::{DepartLane, DepartPos, DepartSpeed};
use super::read::Reader;
use super::{Common, DEFAULT_VTYPE, RouteRef, routing};
use crate::error::ScenarioError;
use crate::support::Refusal;

impl Reader<'_> {
    /// Type, route and departure attributes of a vehicle, trip or flow.
    pub(super) fn common(
        &mut self,
        n: roxmltree::Node<'_, '_>,
        at: &str,
        err: &dyn Fn(String) -> ScenarioError,
    ) -> Result<Common, ScenarioError> {
        let id = n.attribute("id").unwrap_or("").to_string();
        if id.is_empty() {
            return Err(err(format!(
                "<{}> lacks the attribute `id`",
                n.tag_name().name()
            )));
        }
        let type_name = n.attribute("type").unwrap_or(DEFAULT_VTYPE);
        let vtype = self.type_ids.get(type_name).cloned().ok_or_else(|| {
            err(format!(
                "`{id}` has the unknown type `{type_name}`; define the <vType> above it"
            ))
        })?;
        self.unsupported_children(n, at, &id);
        let route = if let Some(r) = n.children().find(|c| c.has_tag_name("route")) {
            RouteRef::Edges(self.edges_of(r, err)?)
        } else if let Some(name) = n.attribute("route") {
            self.route_ids.get(name).cloned().ok_or_else(|| {
                err(format!(
                    "`{id}` names the unknown route `{name}`; define the <route> above it"
                ))
            })?
        } else if let (Some(from), Some(to)) = (n.attribute("from"), n.attribute("to")) {
            let via = crate::xml::words(n, "via");
            for e in std::iter::once(from)
                .chain(std::iter::once(to))
                .chain(via.iter().map(String::as_str))
            {
                if self.net.edge(e).is_none() {
                    return Err(err(format!(
                        "`{id}` names the edge `{e}`, which is not in the net"
                    )));
                }
            }
            let edges = routing::route(self.net, from, to, &via).ok_or_else(|| {
                err(format!("no connection between edge `{from}` and edge `{to}` for `{id}` (SUMO quits on such a trip)"))
            })?;
            RouteRef::Edges(Arc::new(edges))
        } else if n.attribute("fromJunction").is_some() || n.attribute("fromTaz").is_some() {
            return Err(err(format!(
                "`{id}` starts at a junction or TAZ; greentime reads routes, edges (from/to/via) only"
            )));
        } else {
            return Err(err(format!(
                "`{id}` has no route: expected `route`, a <route> child, or `from` and `to`"
            )));
        };
        let parse = |name: &'static str| n.attribute(name).map(|v| (name, v));
        let lane = match parse("departLane") {
            None => DepartLane::BestProb,
            Some((a, v)) => DepartLane::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departLane")))?,
        };
        let pos = match parse("departPos") {
            None => DepartPos::Base,
            Some((a, v)) => DepartPos::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departPos")))?,
        };
        let speed = match parse("departSpeed") {
            None => DepartSpeed::Avg,
            Some((a, v)) => DepartSpeed::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departSpeed")))?,
        };
        if matches!(pos, DepartPos::RandomFree | DepartPos::Stop) {
            self.set.unsupported.push(Refusal {
                feature: format!("departPos=\"{pos}\""),
                element: format!("`{id}` at {at}"),
                fix: crate::support::USE_SUMO.into(),
            });
        }
        for a in [
            "arrivalLane",
            "arrivalPos",
            "arrivalSpeed",
            "departPosLat",
            "departEdge",
        ] {
            if let Some(v) = n.attribute(a)
                && !matches!(v, "current" | "max" | "center" | "0")
            {
                self.set.unsupported.push(Refusal {
                    feature: format!("{a}=\"{v}\""),
                    element: format!("`{id}` at {at}"),
                    fix: crate::support::USE_SUMO.into(),
                });
            }
        }
        let speed_factor = match n.attribute("speedFactor") {
            None => None,
            Some(v) => Some(
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| {
                        err(format!(
                            "`{id}`: speedFactor=\"{v}\" is not a positive factor"
                        ))
                    })?,
            ),
        };
        Ok(Common {
            id,
            vtype,
            route,
            lane,
            pos,
            speed,
            speed_factor,
            origin: at.to_string(),
        })
    }
}
