//! Area-weighted sampling of a mesh into points with normals.
