//! .oabvh files (todo)
