//! The one place where a wgpu adapter and device are chosen, logged, and `WGPU_BACKEND` honoured.
//!
//! Every GPU user in tagrasp (the headless renderer, the benches, the tests) gets its device from
//! [`create_headless_context`]. The choice:
//!
//! 1. the backends are `WGPU_BACKEND` when set (`vulkan`, `gl`, `metal`, `dx12`, comma separated),
//!    else all that this build supports;
//! 2. `WGPU_ADAPTER_NAME`, when set, keeps only adapters whose name contains it (case-insensitive);
//! 3. among the rest, [`AdapterPreference::Gpu`] takes a discrete GPU, then an integrated, a
//!    virtual, an unknown one, and a software rasteriser last; [`AdapterPreference::Cpu`] (tests,
//!    golden images) takes a software rasteriser (Mesa lavapipe or llvmpipe) first. Ties go to
//!    Vulkan, then Metal, DX12, GL.
//!
//! No display is needed: Vulkan lavapipe and GL llvmpipe (EGL surfaceless) both work headless.

use std::fmt;

/// Which kind of adapter to prefer when several are available.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A real GPU (discrete first); a software rasteriser only when there is nothing else.
    #[default]
    Gpu,
    /// A software rasteriser (`DeviceType::Cpu`: lavapipe, llvmpipe) first: reproducible images for
    /// tests and golden files.
    Cpu,
}

/// What to ask for: backends, an adapter-name filter and a preference.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterRequest {
    /// Backends to enumerate.
    pub backends: wgpu::Backends,
    /// Keep only adapters whose name contains this (case-insensitive).
    pub name_contains: Option<String>,
    /// Which kind to take among the remaining adapters.
    pub prefer: AdapterPreference,
}

impl AdapterRequest {
    /// The request given by the environment: `WGPU_BACKEND` (all backends when unset) and
    /// `WGPU_ADAPTER_NAME`.
    pub fn from_env(prefer: AdapterPreference) -> Self {
        let name_contains = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.trim().to_owned())
            .filter(|s| !s.is_empty());
        Self {
            backends: wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all()),
            name_contains,
            prefer,
        }
    }
}

/// The adapter in use, for logs and for the files a run writes (`views.json` records it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    /// Adapter name, e.g. `"llvmpipe (LLVM 15.0.7, 256 bits)"`.
    pub name: String,
    /// Backend, lower case: `"vulkan"`, `"gl"`, `"metal"`, `"dx12"`.
    pub backend: String,
    /// Device type, lower case: `"cpu"`, `"discrete_gpu"`, `"integrated_gpu"`, `"virtual_gpu"`,
    /// `"other"`.
    pub device_type: String,
    /// Driver name and version as the driver reports them (may be empty).
    pub driver: String,
}

impl AdapterSummary {
    /// The summary of a wgpu adapter.
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        let driver = match (info.driver.trim(), info.driver_info.trim()) {
            ("", d) | (d, "") => d.to_owned(),
            (a, b) => format!("{a} {b}"),
        };
        Self {
            name: info.name.clone(),
            backend: backend_name(info.backend).to_owned(),
            device_type: device_type_name(info.device_type).to_owned(),
            driver,
        }
    }

    /// Whether this is a software rasteriser (lavapipe, llvmpipe, WARP, SwiftShader).
    pub fn is_software(&self) -> bool {
        self.device_type == "cpu"
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        write!(f, ")")
    }
}

/// A wgpu instance, adapter, device and queue, and a summary of the adapter.
#[derive(Debug)]
pub struct GpuContext {
    /// The instance the adapter came from.
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// The device's queue.
    pub queue: wgpu::Queue,
    /// Name, backend, device type and driver of the adapter.
    pub info: AdapterSummary,
}

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter matched the request.
    #[error(
        "no GPU adapter found (backends {backends}{filter}; adapters seen: {seen}); on a machine \
         without a GPU install Mesa's software rasterisers (apt install mesa-vulkan-drivers \
         libvulkan1, or libegl1 for WGPU_BACKEND=gl)"
    )]
    NoAdapter {
        /// The backends that were searched.
        backends: String,
        /// `", name containing ..."` when `WGPU_ADAPTER_NAME` filtered, else empty.
        filter: String,
        /// The adapters that exist but did not match (or `none`).
        seen: String,
    },
    /// The adapter refused to create a device.
    #[error("could not create a device on {adapter}: {message}")]
    RequestDevice {
        /// The adapter.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The caller's data cannot be rendered (sizes, lengths, non-finite values).
    #[error("invalid render input: {0}")]
    InvalidInput(String),
    /// wgpu reported an error while creating resources or rendering.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Reading the rendered images back failed.
    #[error("reading the rendered image back from the GPU failed: {0}")]
    Readback(String),
}

/// Creates the instance, adapter, device and queue, choosing the adapter as the module docs say
/// (`WGPU_BACKEND` and `WGPU_ADAPTER_NAME` honoured), and logs the choice.
pub fn create_headless_context(prefer: AdapterPreference) -> Result<GpuContext, RenderError> {
    create_context(&AdapterRequest::from_env(prefer))
}

/// Like [`create_headless_context`] with an explicit request instead of the environment.
pub fn create_context(request: &AdapterRequest) -> Result<GpuContext, RenderError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = request.backends;
    desc.flags = wgpu::InstanceFlags::default().with_env();
    desc.backend_options = wgpu::BackendOptions::default().with_env();
    let instance = wgpu::Instance::new(desc);
    let adapters = pollster::block_on(instance.enumerate_adapters(request.backends));
    let seen: Vec<String> = adapters
        .iter()
        .map(|a| AdapterSummary::of(&a.get_info()).to_string())
        .collect();
    let no_adapter = || RenderError::NoAdapter {
        backends: backends_name(request.backends),
        filter: request
            .name_contains
            .as_ref()
            .map(|n| format!(", name containing {n:?}"))
            .unwrap_or_default(),
        seen: if seen.is_empty() {
            "none".to_owned()
        } else {
            seen.join("; ")
        },
    };
    let adapter = choose_adapter(adapters, request).ok_or_else(no_adapter)?;
    let info = AdapterSummary::of(&adapter.get_info());
    tracing::info!(
        adapter = %info.name,
        backend = %info.backend,
        device_type = %info.device_type,
        driver = %info.driver,
        "chose GPU adapter"
    );
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("tagrasp"),
        required_features: wgpu::Features::empty(),
        required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|e| RenderError::RequestDevice {
        adapter: info.to_string(),
        message: e.to_string(),
    })?;
    // Errors are caught with error scopes where they can happen; anything else is logged instead of
    // wgpu's default of panicking.
    device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
        tracing::error!("uncaptured wgpu error: {e}");
    }));
    device.set_device_lost_callback(|reason, message| {
        if reason != wgpu::DeviceLostReason::Destroyed {
            tracing::error!("GPU device lost ({reason:?}): {message}");
        }
    });
    Ok(GpuContext {
        instance,
        adapter,
        device,
        queue,
        info,
    })
}

/// The adapter a request picks from `adapters`, `None` if none matches.
fn choose_adapter(adapters: Vec<wgpu::Adapter>, request: &AdapterRequest) -> Option<wgpu::Adapter> {
    let filter = request.name_contains.as_ref().map(|n| n.to_lowercase());
    adapters
        .into_iter()
        .map(|a| (a.get_info(), a))
        .filter(|(info, _)| {
            filter
                .as_ref()
                .is_none_or(|f| info.name.to_lowercase().contains(f))
        })
        .min_by_key(|(info, _)| {
            (
                device_type_rank(info.device_type, request.prefer),
                backend_rank(info.backend),
            )
        })
        .map(|(_, a)| a)
}

/// Lower is preferred.
fn device_type_rank(t: wgpu::DeviceType, prefer: AdapterPreference) -> u8 {
    use wgpu::DeviceType as D;
    let gpu_rank = match t {
        D::DiscreteGpu => 0,
        D::IntegratedGpu => 1,
        D::VirtualGpu => 2,
        D::Other => 3,
        D::Cpu => 4,
    };
    match prefer {
        AdapterPreference::Gpu => gpu_rank,
        AdapterPreference::Cpu if t == D::Cpu => 0,
        AdapterPreference::Cpu => gpu_rank + 1,
    }
}

/// Lower is preferred.
fn backend_rank(b: wgpu::Backend) -> u8 {
    match b {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        wgpu::Backend::Gl => 3,
        _ => 4,
    }
}

fn backend_name(b: wgpu::Backend) -> &'static str {
    match b {
        wgpu::Backend::Vulkan => "vulkan",
        wgpu::Backend::Metal => "metal",
        wgpu::Backend::Dx12 => "dx12",
        wgpu::Backend::Gl => "gl",
        wgpu::Backend::BrowserWebGpu => "webgpu",
        wgpu::Backend::Noop => "noop",
    }
}

fn backends_name(b: wgpu::Backends) -> String {
    let names: Vec<&str> = [
        (wgpu::Backends::VULKAN, "vulkan"),
        (wgpu::Backends::METAL, "metal"),
        (wgpu::Backends::DX12, "dx12"),
        (wgpu::Backends::GL, "gl"),
        (wgpu::Backends::BROWSER_WEBGPU, "webgpu"),
    ]
    .into_iter()
    .filter(|(flag, _)| b.contains(*flag))
    .map(|(_, name)| name)
    .collect();
    if names.is_empty() {
        "none".to_owned()
    } else {
        names.join(",")
    }
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::Cpu => "cpu",
        wgpu::DeviceType::DiscreteGpu => "discrete_gpu",
        wgpu::DeviceType::IntegratedGpu => "integrated_gpu",
        wgpu::DeviceType::VirtualGpu => "virtual_gpu",
        wgpu::DeviceType::Other => "other",
    }
}
