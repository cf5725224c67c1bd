//! Attribute readers the XML inputs (nets, route and additional files) share; each caller
//! words its own error.

/// Attribute `name` of `n` as a finite number >= 0: `Ok(None)` when it is absent, `Err` with
/// the text as written when it is not such a number.
pub(crate) fn non_negative<'a>(
    n: roxmltree::Node<'a, '_>,
    name: &str,
) -> Result<Option<f64>, &'a str> {
    match n.attribute(name) {
        None => Ok(None),
        Some(s) => s
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
            .map(Some)
            .ok_or(s),
    }
}

/// The whitespace-separated words of attribute `name` of `n` (none when it is absent).
pub(crate) fn words(n: roxmltree::Node<'_, '_>, name: &str) -> Vec<String> {
    n.attribute(name)
        .unwrap_or("")
        .split_whitespace()
        .map(str::to_string)
        .collect()
}
