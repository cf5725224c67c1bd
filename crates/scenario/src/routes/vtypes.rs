//! `<vType>` elements: a vehicle class's SUMO 1.28 defaults, overridden attribute by attribute,
//! and what a Krauss-only engine cannot honour (another car-following model, action steps,
//! junction-model parameters, ...), kept for the native engine's refusals.

use crate::vtype::{EmissionClass, VClass, VehicleType};

/// A vehicle type of a route file.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteType {
    /// `id`.
    pub id: String,
    /// `vClass` as written (default `passenger`).
    pub vclass: String,
    /// The car-following parameters and speed-factor distribution.
    pub params: VehicleType,
    /// The emission class, when the native engine has its coefficients.
    pub emission: Option<EmissionClass>,
    /// Mass, kg (HBEFA4's coasting threshold).
    pub mass_kg: f64,
    /// Frontal area, m² (width × height × π/4, or the `frontSurfaceArea` parameter).
    pub front_area_m2: f64,
    /// Weight in a `vTypeDistribution` (`probability`, default 1).
    pub probability: f64,
    /// Attributes the native engine does not model, as `name="value"`.
    pub unsupported: Vec<String>,
    /// Where the type is defined (file and line), for messages.
    pub origin: String,
    /// The element's attributes as written (for handing the type to SUMO unchanged).
    pub attributes: Vec<(String, String)>,
    /// Its `<param key value>` children as written.
    pub params_xml: Vec<(String, String)>,
}

/// Attributes that only draw, label or size things the native engine does not simulate.
const IGNORED: &[&str] = &[
    "id",
    "vClass",
    "color",
    "guiShape",
    "imgFile",
    "personCapacity",
    "containerCapacity",
    "boardingDuration",
    "loadingDuration",
    "osgFile",
    "probability",
    "latAlignment",
    "minGapLat",
    "maxSpeedLat",
    "lcStrategic",
    "lcCooperative",
    "lcSpeedGain",
    "lcKeepRight",
    "lcSublane",
    "lcPushy",
    "lcAssertive",
    "lcImpatience",
    "lcTimeToImpatience",
    "lcAccelLat",
    "lcLookaheadLeft",
    "lcSpeedGainRight",
    "lcMaxSpeedLatStanding",
    "lcMaxSpeedLatFactor",
    "lcOpposite",
    "lcOvertakeRight",
    "lcKeepRightAcceptanceTime",
    "lcOvertakeDeltaSpeedFactor",
    "lcSigma",
    "collisionMinGapFactor",
    "timeToTeleport",
    "timeToTeleportBidi",
    "parkingBadges",
    "manoeuverAngleTimes",
];

/// Parses a speed-factor attribute into (mean, dev, min, max), `None` meaning "keep".
type Distribution = (f64, Option<f64>, Option<f64>, Option<f64>);

fn parse_speed_factor(s: &str) -> Option<Distribution> {
    let s = s.trim();
    if let Some(inner) = s
        .strip_prefix("normc(")
        .or_else(|| s.strip_prefix("norm("))
        .and_then(|r| r.strip_suffix(')'))
    {
        let v: Vec<f64> = inner
            .split(',')
            .map(|x| x.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()?;
        return match v.as_slice() {
            [m, d] => Some((*m, Some(*d), Some(f64::NEG_INFINITY), Some(f64::INFINITY))),
            [m, d, lo] => Some((*m, Some(*d), Some(*lo), Some(f64::INFINITY))),
            [m, d, lo, hi] => Some((*m, Some(*d), Some(*lo), Some(*hi))),
            _ => None,
        };
    }
    let m: f64 = s.parse().ok().filter(|x: &f64| x.is_finite() && *x > 0.0)?;
    Some((m, None, None, None))
}

/// A `<vType .../>` element's text read as [`parse_vtype`] reads it (for types greentime
/// writes itself).
pub fn vtype_from_xml(xml: &str, origin: &str) -> Result<RouteType, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("{origin}: {e}"))?;
    parse_vtype(doc.root_element(), origin.to_string())
        .map_err(|(a, m)| format!("{origin}: `{a}`: {m}"))
}

/// Reads a `<vType>`; errors are (attribute, message).
pub fn parse_vtype(
    node: roxmltree::Node<'_, '_>,
    origin: String,
) -> Result<RouteType, (String, String)> {
    let id = node.attribute("id").unwrap_or("").to_string();
    let vclass = node.attribute("vClass").unwrap_or("passenger").to_string();
    let class = VClass::from_sumo(&vclass);
    let defaults = class.unwrap_or(VClass::Passenger).defaults();
    let mut t = defaults.params;
    let mut unsupported = Vec::new();
    if class.is_none() {
        unsupported.push(format!("vClass=\"{vclass}\""));
    }
    let num = |name: &str| -> Result<Option<f64>, (String, String)> {
        crate::xml::non_negative(node, name).map_err(|s| {
            (
                name.to_string(),
                format!("\"{s}\" is not a non-negative number"),
            )
        })
    };
    let set = |x: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *x = v;
        }
    };
    set(&mut t.length_m, num("length")?);
    set(&mut t.min_gap_m, num("minGap")?);
    set(&mut t.max_speed_mps, num("maxSpeed")?);
    set(&mut t.accel_mps2, num("accel")?);
    let decel = num("decel")?;
    set(&mut t.decel_mps2, decel);
    // SUMO: emergencyDecel defaults to max(decel, the class's), apparentDecel to decel
    t.emergency_decel_mps2 =
        num("emergencyDecel")?.unwrap_or(t.decel_mps2.max(defaults.params.emergency_decel_mps2));
    t.apparent_decel_mps2 = num("apparentDecel")?.unwrap_or(t.decel_mps2);
    set(&mut t.sigma, num("sigma")?);
    set(&mut t.tau_s, num("tau")?);
    if t.sigma > 1.0 {
        return Err(("sigma".into(), format!("{} lies outside [0, 1]", t.sigma)));
    }
    if t.tau_s <= 0.0 || t.decel_mps2 <= 0.0 || t.accel_mps2 <= 0.0 || t.length_m <= 0.0 {
        return Err(("tau/decel/accel/length".into(), "must be positive".into()));
    }
    if let Some(s) = node.attribute("speedFactor") {
        let (m, d, lo, hi) = parse_speed_factor(s).ok_or_else(|| {
            (
                "speedFactor".to_string(),
                format!("\"{s}\" is not a factor or normc(mean,dev,min,max)"),
            )
        })?;
        t.speed_factor_mean = m;
        if let Some(d) = d {
            t.speed_dev = d;
        }
        if let Some(lo) = lo {
            t.speed_factor_min = lo;
        }
        if let Some(hi) = hi {
            t.speed_factor_max = hi;
        }
    }
    if let Some(d) = num("speedDev")? {
        t.speed_dev = d;
    }
    if t.speed_dev > 0.0 {
        if !t.speed_factor_min.is_finite() || t.speed_factor_min < 0.0 {
            unsupported.push(format!(
                "speedFactor=\"{}\" (a distribution without a lower bound >= 0)",
                node.attribute("speedFactor").unwrap_or("")
            ));
        }
        // SUMO 1.28 refuses distributions whose bounds lie beyond 3 deviations of the mean
        let (m, d) = (t.speed_factor_mean, t.speed_dev);
        if t.speed_factor_max < m - 3.0 * d || t.speed_factor_min > m + 3.0 * d {
            return Err((
                "speedFactor".into(),
                format!(
                    "bounds [{}, {}] lie more than 3 deviations from the mean {m} (deviation {d}); SUMO refuses such a distribution",
                    t.speed_factor_min, t.speed_factor_max
                ),
            ));
        }
    }
    let emission_name = node
        .attribute("emissionClass")
        .unwrap_or(defaults.emission)
        .to_string();
    let emission = EmissionClass::from_sumo(&emission_name);
    if emission.is_none() {
        unsupported.push(format!("emissionClass=\"{emission_name}\""));
    }
    let mass_kg = num("mass")?.unwrap_or(defaults.mass_kg);
    let width = num("width")?.unwrap_or(defaults.width_m);
    let height = num("height")?.unwrap_or(defaults.height_m);
    let mut front_area_m2 = width * height * std::f64::consts::PI / 4.0;
    for p in node.children().filter(|n| n.is_element()) {
        match p.tag_name().name() {
            "param" => {
                if p.attribute("key") == Some("frontSurfaceArea")
                    && let Some(v) = p.attribute("value").and_then(|v| v.parse().ok())
                {
                    front_area_m2 = v;
                }
            }
            other => unsupported.push(format!("<{other}> (another car-following model)")),
        }
    }
    for a in node.attributes() {
        let (name, value) = (a.name(), a.value());
        let known = [
            "length",
            "minGap",
            "maxSpeed",
            "accel",
            "decel",
            "emergencyDecel",
            "apparentDecel",
            "sigma",
            "tau",
            "speedFactor",
            "speedDev",
            "emissionClass",
            "mass",
            "width",
            "height",
        ];
        if known.contains(&name) || IGNORED.contains(&name) {
            continue;
        }
        let default_ok = match name {
            "carFollowModel" => value == "Krauss",
            "laneChangeModel" => value == "LC2013" || value == "default",
            "actionStepLength" | "sigmaStep" => value.parse::<f64>().is_ok_and(|v| v == 1.0),
            "startupDelay" => value.parse::<f64>().is_ok_and(|v| v == 0.0),
            _ => false,
        };
        if !default_ok {
            unsupported.push(format!("{name}=\"{value}\""));
        }
    }
    let probability = num("probability")?.unwrap_or(1.0);
    Ok(RouteType {
        id,
        vclass,
        params: t,
        emission,
        mass_kg,
        front_area_m2,
        probability,
        unsupported,
        origin,
        attributes: node
            .attributes()
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect(),
        params_xml: node
            .children()
            .filter(|c| c.has_tag_name("param"))
            .map(|c| {
                (
                    c.attribute("key").unwrap_or("").to_string(),
                    c.attribute("value").unwrap_or("").to_string(),
                )
            })
            .collect(),
    })
}
