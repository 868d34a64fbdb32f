//! Where in a TOML text an error sits: the dotted key and the 1-based line, from a byte offset.
//!
//! The `toml` crate reports a byte span; users want `file:line: key: problem`. These helpers are
//! plain text scans, shared by the scenario loader and the node config so both name keys alike
//! (`robot_types[1].count`, `timing.tick_ms`).

/// The dotted key (with the table header it sits under) at byte offset `at`, and its line.
pub fn locate_key(text: &str, at: usize) -> (String, Option<usize>) {
    let at = at.min(text.len());
    let line_index = text.as_bytes()[..at]
        .iter()
        .filter(|&&b| b == b'\n')
        .count();
    let lines: Vec<&str> = text.lines().collect();
    let line_text = lines.get(line_index).copied().unwrap_or("").trim();
    let mut header = String::new();
    let mut array_counts: std::collections::BTreeMap<String, usize> = Default::default();
    for line in lines.iter().take(line_index + 1) {
        let trimmed = line.trim();
        if let Some(name) = trimmed
            .strip_prefix("[[")
            .and_then(|rest| rest.split("]]").next())
        {
            let name = name.trim().to_string();
            let count = array_counts.entry(name.clone()).or_insert(0);
            header = format!("{name}[{count}]");
            *count += 1;
        } else if let Some(name) = trimmed
            .strip_prefix('[')
            .and_then(|rest| rest.split(']').next())
        {
            header = name.trim().to_string();
        }
    }
    let is_header = line_text.starts_with('[');
    let leaf = line_text.split('=').next().unwrap_or("").trim().to_string();
    let key = if is_header || line_text.is_empty() {
        if header.is_empty() {
            String::from("(top level)")
        } else {
            header
        }
    } else if header.is_empty() {
        leaf
    } else {
        format!("{header}.{leaf}")
    };
    (key, Some(line_index + 1))
}

/// The 1-based line of the first `leaf = ...` where `leaf` is the last part of the dotted
/// `key`, for errors found after parsing (best effort: the first such line).
pub fn find_key_line(text: &str, key: &str) -> Option<usize> {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    text.lines()
        .position(|line| {
            line.split('=')
                .next()
                .is_some_and(|key| key.trim() == leaf && line.contains('='))
        })
        .map(|index| index + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str =
        "seed = 1\n\n[timing]\ntick_ms = \"fast\"\n\n[[robot]]\nx = 1\n[[robot]]\nx = oops\n";

    #[test]
    fn keys_are_dotted_under_their_table() {
        let at = TEXT.find("\"fast\"").unwrap();
        assert_eq!(
            locate_key(TEXT, at),
            ("timing.tick_ms".to_string(), Some(4))
        );
        let at = TEXT.find("oops").unwrap();
        assert_eq!(locate_key(TEXT, at), ("robot[1].x".to_string(), Some(9)));
        assert_eq!(locate_key(TEXT, 0), ("seed".to_string(), Some(1)));
        let at = TEXT.find("[timing]").unwrap();
        assert_eq!(locate_key(TEXT, at), ("timing".to_string(), Some(3)));
        // An offset past the end is clamped, never a panic.
        assert_eq!(locate_key(TEXT, 10_000).1, Some(10));
    }

    #[test]
    fn find_key_line_uses_the_leaf() {
        assert_eq!(find_key_line(TEXT, "timing.tick_ms"), Some(4));
        assert_eq!(find_key_line(TEXT, "robot[0].x"), Some(7));
        assert_eq!(find_key_line(TEXT, "nope"), None);
    }
}
