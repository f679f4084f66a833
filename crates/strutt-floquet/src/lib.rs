//! strutt-floquet (under construction).
