//! Viewport renderer: paints point clouds, lines and grasp glyphs into a caller render pass.
