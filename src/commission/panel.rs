//! The panel test's sequence (pure).
