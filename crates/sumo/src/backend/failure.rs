//! An error with what SUMO said: SUMO prints why it stopped on its stderr, which the backend
//! keeps in its folder.

use std::path::Path;

use greentime_simulator::{SimError, with_sources};

use super::SumoSim;

impl SumoSim {
    /// Turns an error into one that says what SUMO reported, after stopping it.
    pub(super) fn fail(&mut self, e: SimError) -> SimError {
        self.conn = None;
        let _ = self.child.kill();
        let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
        let text = std::fs::read_to_string(self.dir.path().join("sumo.stderr")).unwrap_or_default();
        let what = with_sources(&e);
        let said = tail_of(&beyond(&text, &what));
        let said = if said.is_empty() {
            String::new()
        } else {
            format!("; sumo said: {said}")
        };
        SimError::Stopped {
            message: format!(
                "SUMO backend at t = {} s: {what} (sumo {status}){said}",
                self.time_s
            ),
            cause: Some(Box::new(e)),
        }
    }
}

/// The last lines SUMO wrote to `path`, each distinct line once (SUMO repeats an error once
/// per object it concerns), joined with ` | `.
pub(super) fn read_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    tail_of(&text)
}

/// The lines of SUMO's output that `error` does not already say (SUMO also prints the error it
/// answers a TraCI command with).
fn beyond(text: &str, error: &str) -> String {
    text.lines()
        .filter(|l| {
            let core = l.trim().trim_start_matches("Error: ");
            let core = match core.strip_prefix("Answered with error to command ") {
                Some(rest) => rest.split_once(": ").map_or(rest, |(_, r)| r),
                None => core,
            };
            core.is_empty() || !error.contains(core.trim_end_matches('.'))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn tail_of(text: &str) -> String {
    let mut lines: Vec<(&str, usize)> = Vec::new();
    for l in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        match lines.iter_mut().find(|(seen, _)| *seen == l) {
            Some((_, n)) => *n += 1,
            None => lines.push((l, 1)),
        }
    }
    lines[lines.len().saturating_sub(5)..]
        .iter()
        .map(|&(l, n)| {
            if n > 1 {
                format!("{l} (×{n})")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sumo_errors_repeated_per_object_are_reported_once() {
        let said = "Error: The tls 'C' is not known.\nError: The tls 'C' is not known.\n\nError: The tls 'C' is not known.\nQuitting (on error).\n";
        assert_eq!(
            tail_of(said),
            "Error: The tls 'C' is not known. (×3) | Quitting (on error)."
        );
        assert_eq!(tail_of("a\nb\n"), "a | b");
        // what the TraCI error already says is not said again
        let error = "SUMO answered command 0xC2 with an error: Traffic light 'X' is not known";
        let said = "Error: Answered with error to command 0xc2: Traffic light 'X' is not known.\nQuitting (on error).\n";
        assert_eq!(tail_of(&beyond(said, error)), "Quitting (on error).");
    }
}
