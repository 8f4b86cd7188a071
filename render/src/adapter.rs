//! The one place where a wgpu adapter and device are chosen, logged, and `WGPU_BACKEND` honoured.
