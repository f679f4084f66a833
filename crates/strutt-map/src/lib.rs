//! strutt-map (under construction).
