//! Pre-load sizing (in progress).
