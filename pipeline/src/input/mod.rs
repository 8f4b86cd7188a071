//! Object input: STL, OBJ, PLY, PCD and XYZ files into an Object.
