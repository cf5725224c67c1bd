//! Signal programs as a SUMO network stores them: `<tlLogic>` elements, each a cycle of phases
//! (a state string and a duration), read as they are; [`crate::init`] turns one into the
//! green phases and transitions greentime's controllers work with.

use crate::error::{ScenarioError, read_text};

/// One `<phase>` of a `<tlLogic>`.
#[derive(Debug, Clone, PartialEq)]
pub struct TlPhase {
    /// Duration, s (SUMO's `duration`).
    pub duration_s: f64,
    /// One character per link index (`G g y r u s o O`).
    pub state: String,
    /// `minDur`, s, when the net gives it.
    pub min_dur_s: Option<f64>,
    /// `maxDur`, s, when the net gives it.
    pub max_dur_s: Option<f64>,
    /// `name`, when the net gives it.
    pub name: Option<String>,
    /// Line of the element in the net file (for messages).
    pub line: usize,
}

/// One `<tlLogic>`: a traffic light's program.
#[derive(Debug, Clone, PartialEq)]
pub struct TlProgram {
    /// The traffic light's id (`id`).
    pub id: String,
    /// `programID`.
    pub program_id: String,
    /// `type`: `static`, `actuated`, `delay_based`, `NEMA`, ...
    pub kind: String,
    /// `offset`, s: the program's time shift.
    pub offset_s: f64,
    /// The cycle, in order.
    pub phases: Vec<TlPhase>,
    /// Line of the element in the net file.
    pub line: usize,
}

impl TlProgram {
    /// The cycle's length, s.
    pub fn cycle_s(&self) -> f64 {
        self.phases.iter().map(|p| p.duration_s).sum()
    }
}

/// The `<tlLogic>` elements of a SUMO additional file.
pub fn programs_from_file(path: &std::path::Path) -> Result<Vec<TlProgram>, ScenarioError> {
    let origin = path.display().to_string();
    let text = read_text(path, "a SUMO additional file")?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| ScenarioError::Net {
        path: origin.clone(),
        line: Some(e.pos().row as usize),
        message: format!("not well-formed XML ({e}); expected a SUMO additional file"),
    })?;
    parse_programs(&doc, doc.root_element(), &origin)
}

/// Reads every `<tlLogic>` child of `root` (a `<net>` or `<additional>` element).
pub(crate) fn parse_programs(
    doc: &roxmltree::Document<'_>,
    root: roxmltree::Node<'_, '_>,
    origin: &str,
) -> Result<Vec<TlProgram>, ScenarioError> {
    let line_of = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
    let err = |n: roxmltree::Node, message: String| ScenarioError::Net {
        path: origin.to_string(),
        line: Some(line_of(n)),
        message,
    };
    let seconds = |n: roxmltree::Node, name: &str| -> Result<Option<f64>, ScenarioError> {
        crate::xml::non_negative(n, name).map_err(|s| {
            err(
                n,
                format!(
                    "<{}> attribute `{name}`=\"{s}\" is not a duration; expected seconds >= 0",
                    n.tag_name().name()
                ),
            )
        })
    };
    let mut programs = Vec::new();
    for tl in root.children().filter(|n| n.has_tag_name("tlLogic")) {
        let id = tl
            .attribute("id")
            .ok_or_else(|| err(tl, "<tlLogic> lacks the attribute `id`".into()))?;
        let mut phases = Vec::new();
        for p in tl.children().filter(|n| n.has_tag_name("phase")) {
            let duration_s = seconds(p, "duration")?
                .ok_or_else(|| err(p, "<phase> lacks the attribute `duration`".into()))?;
            let state = p
                .attribute("state")
                .ok_or_else(|| err(p, "<phase> lacks the attribute `state`".into()))?;
            if let Some(c) = state.chars().find(|c| !"GgyrusoO".contains(*c)) {
                return Err(err(
                    p,
                    format!(
                        "phase state \"{state}\" of traffic light `{id}` holds `{c}`; expected SUMO's signal letters G g y r u s o O"
                    ),
                ));
            }
            phases.push(TlPhase {
                duration_s,
                state: state.to_string(),
                min_dur_s: seconds(p, "minDur")?,
                max_dur_s: seconds(p, "maxDur")?,
                name: p.attribute("name").map(str::to_string),
                line: line_of(p),
            });
        }
        if phases.is_empty() {
            return Err(err(
                tl,
                format!("<tlLogic id=\"{id}\"> has no <phase>; expected its cycle of phases"),
            ));
        }
        let n = phases[0].state.chars().count();
        if let Some(p) = phases.iter().find(|p| p.state.chars().count() != n) {
            return Err(ScenarioError::Net {
                path: origin.to_string(),
                line: Some(p.line),
                message: format!(
                    "phase state \"{}\" of traffic light `{id}` has {} characters, the first phase {n}; expected one per link index in every phase",
                    p.state,
                    p.state.chars().count()
                ),
            });
        }
        programs.push(TlProgram {
            id: id.to_string(),
            program_id: tl.attribute("programID").unwrap_or("0").to_string(),
            kind: tl.attribute("type").unwrap_or("static").to_string(),
            offset_s: match tl.attribute("offset") {
                None => 0.0,
                Some(s) => s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    err(tl, format!("<tlLogic> attribute `offset`=\"{s}\" is not a time; expected seconds"))
                })?,
            },
            phases,
            line: line_of(tl),
        });
    }
    Ok(programs)
}
