//! Free-motion simulation of a controller (virtual hand only). Placeholder.
