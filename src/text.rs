//! Text helpers every error message shares.

/// The first character lowercased, for wrapping messages of other libraries; an acronym
/// (`DBC file ...`, `EOF`) is left as it is.
pub fn lowercase_first(text: &str) -> String {
    let mut chars = text.chars();
    match (chars.next(), chars.next()) {
        (Some(_), Some(second)) if second.is_uppercase() => text.to_owned(),
        (Some(first), _) => first.to_lowercase().chain(text[first.len_utf8()..].chars()).collect(),
        (None, _) => String::new(),
    }
}

/// An error and its causes on one line, `outer: inner: ...`, each lowercased as
/// [`lowercase_first`] does (the standard library's `No such file or directory` among them).
pub fn error_chain(error: &(dyn std::error::Error + 'static)) -> String {
    let mut line = lowercase_first(&error.to_string());
    let mut cause = error.source();
    while let Some(inner) = cause {
        line.push_str(": ");
        line.push_str(&lowercase_first(&inner.to_string()));
        cause = inner.source();
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_letter_is_lowercased_unless_it_starts_an_acronym() {
        assert_eq!(lowercase_first("No such file"), "no such file");
        assert_eq!(lowercase_first("DBC file"), "DBC file");
        assert_eq!(lowercase_first("É"), "é");
        assert_eq!(lowercase_first(""), "");
    }

    #[test]
    fn a_chain_is_one_lowercase_line() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let error = anyhow::Error::new(io).context("cannot read x.eds");
        assert_eq!(error_chain(error.as_ref()), "cannot read x.eds: no such file or directory");
    }
}
