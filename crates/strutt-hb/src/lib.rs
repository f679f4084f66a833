//! strutt-hb (under construction).
