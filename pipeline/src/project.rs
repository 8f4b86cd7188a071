//! Projection of 2D masks back to 3D: labelled subparts as a vocabulary.
