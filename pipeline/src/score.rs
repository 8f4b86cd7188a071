//! The paper's task score C(g, T) and the ranking of an archive.
