//! SVG figures of plans (to be written).
