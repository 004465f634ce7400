//! What an error message adds for a wrong key or value: the nearest valid key (a typo,
//! the same key in other units) and what a number-typed key takes.

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or "unknown variant"), the
/// expected name closest to `x`, if it is close enough to be a likely typo.
pub(super) fn suggestion(message: &str) -> Option<String> {
    if !(message.starts_with("unknown field `") || message.starts_with("unknown variant `")) {
        return None;
    }
    // Back-quoted names are the odd pieces: the unknown one first, then the expected ones.
    let mut names = message.split('`').skip(1).step_by(2);
    let unknown = names.next()?;
    // Close: a small edit, or one name a prefix of the other (`power` for `power_w`), or
    // the same name in other units (`fov_rad` for `fov_deg`).
    let stem = |name: &str| name.rsplit_once('_').map(|(stem, _)| stem.to_owned());
    let close = |name: &str, distance: usize| {
        distance <= 2
            || distance * 3 <= name.len()
            || (!unknown.is_empty() && (name.starts_with(unknown) || unknown.starts_with(name)))
            || (stem(unknown).is_some() && stem(unknown) == stem(name))
    };
    names
        .map(|name| (edit_distance(unknown, name), name))
        .filter(|&(distance, name)| close(name, distance))
        .min()
        .map(|(_, name)| name.to_owned())
}

/// The unit a key's suffix names (`fov_deg`: degrees), for hints.
pub(super) fn unit_of(key: &str) -> Option<&'static str> {
    // Rates first: `velocity_m_s` is metres per second, not seconds.
    for (rate, unit) in [
        ("_m_s", "metres per second"),
        ("_deg_s", "degrees per second"),
    ] {
        if key.ends_with(rate) {
            return Some(unit);
        }
    }
    let (_, suffix) = key.rsplit_once('_')?;
    Some(match suffix {
        "m" => "metres",
        "mm" => "millimetres",
        "hz" => "hertz",
        "mhz" => "megahertz",
        "ghz" => "gigahertz",
        "w" => "watts",
        "mw" => "milliwatts",
        "deg" => "degrees",
        "rad" => "radians",
        "s" => "seconds",
        "ms" => "milliseconds",
        "db" => "decibels",
        _ => return None,
    })
}

/// For serde's "invalid type/value ..., expected f64|u32|u64": what to write instead, in
/// the unit the key names.
pub(super) fn type_hint(field: &str, message: &str) -> Option<String> {
    if !(message.starts_with("invalid type") || message.starts_with("invalid value")) {
        return None;
    }
    // `camera.resolution[0]` → `resolution`.
    let key = field.rsplit('.').next()?.split('[').next()?;
    let unit = unit_of(key).map_or(String::new(), |u| format!(" in {u}"));
    if message.ends_with("expected f64") {
        Some(format!(
            "; `{key}` takes a plain number{unit} (the unit is in the key's name, not the value)"
        ))
    } else if message.ends_with("expected u32") || message.ends_with("expected u64") {
        Some(format!("; `{key}` takes a whole number ≥ 0{unit}"))
    } else {
        None
    }
}

/// Levenshtein distance over characters.
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_single_edits() {
        assert_eq!(edit_distance("fov_deg", "fov_deg"), 0);
        assert_eq!(edit_distance("fov_dg", "fov_deg"), 1);
        assert_eq!(edit_distance("fvo_deg", "fov_deg"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn suggestions_for_typos_and_missing_unit_suffixes() {
        let msg = "unknown field `fov_dg`, expected one of `position_m`, `fov_deg`, `spp`";
        assert_eq!(suggestion(msg).as_deref(), Some("fov_deg"));
        let msg = "unknown field `power`, expected `type` or `power_w`";
        assert_eq!(suggestion(msg).as_deref(), Some("power_w"));
        let msg = "unknown variant `jitered`, expected `center` or `jittered`";
        assert_eq!(suggestion(msg).as_deref(), Some("jittered"));
        let msg = "unknown field `dir`, expected `directory` or `name`";
        assert_eq!(suggestion(msg).as_deref(), Some("directory"));
        let msg = "unknown field `colour`, expected `file` or `albedo`";
        assert_eq!(suggestion(msg), None);
        assert_eq!(suggestion("invalid type: string \"x\", expected f64"), None);
        // The same name in other units.
        let msg = "unknown field `fov_rad`, expected one of `position_m`, `fov_deg`, `spp`";
        assert_eq!(suggestion(msg).as_deref(), Some("fov_deg"));
        let msg = "unknown field `bin_width_opl_mm`, expected `bin_width_opl_m` or `origin`";
        assert_eq!(suggestion(msg).as_deref(), Some("bin_width_opl_m"));
    }

    #[test]
    fn type_hints_name_the_unit_of_the_key() {
        let hint = type_hint(
            "film.bin_width_opl_m",
            "invalid type: string \"1 mm\", expected f64",
        );
        assert!(
            hint.unwrap()
                .contains("`bin_width_opl_m` takes a plain number in metres")
        );
        let hint = type_hint(
            "camera.resolution[0]",
            "invalid value: integer `-1`, expected u32",
        );
        assert_eq!(
            hint.as_deref(),
            Some("; `resolution` takes a whole number ≥ 0")
        );
        assert_eq!(type_hint("camera", "missing field `fov_deg`"), None);
    }
}
