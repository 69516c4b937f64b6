//! How fine the view is: the ring layouts a host chooses between (`quality=`), and the one for
//! the adapter when it does not choose (`auto`). A coarse level's cells look as large on screen
//! where the level begins at every level, so one figure, the radius, sets it; `bench flight`
//! reports it in pixels for each setting.

use strata_core::world::ring::RingLayout;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quality {
    /// Radius 4 with six coarse levels: a coarse cell spans about 15 px at 1080p where its
    /// level begins; the most a software GPU draws at a usable frame rate.
    Standard,
    /// Radius 8 with five coarse levels: about 7 px, four times the triangles, for a hardware GPU.
    Fine,
}

/// The storage binding the fine view's mesh pool needs: its 8.6 M triangles' indices outgrow
/// WebGPU's default 128 MiB, and the pool grows by doubling, to 256 MiB where `bench flight`
/// measured it; twice that leaves room for a move's meshes waiting beside the drawn ones.
pub const FINE_BINDING: u64 = crate::mesh::pool::MAX_POOL_BUFFER;

/// Adapters that are software, by the words in their names: what a browser or a driver without
/// a usable GPU runs on (Chromium's SwiftShader, Mesa's llvmpipe, Windows' WARP).
const SOFTWARE_NAMES: [&str; 5] = ["swiftshader", "llvmpipe", "lavapipe", "basic render driver", "software"];

impl Quality {
    pub const ALL: [Self; 2] = [Self::Standard, Self::Fine];

    /// What `quality=` takes, `auto` first.
    pub const CHOICES: &str = "`auto` (chosen for the GPU), `standard` or `fine`";

    /// `auto` is `None`: chosen for the adapter.
    pub fn parse(text: &str) -> Result<Option<Self>, String> {
        match text.trim() {
            "auto" => Ok(None),
            "standard" => Ok(Some(Self::Standard)),
            "fine" => Ok(Some(Self::Fine)),
            _ => Err(format!("expected {}", Self::CHOICES)),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Standard => "standard",
            Self::Fine => "fine",
        }
    }

    pub fn layout(self) -> RingLayout {
        match self {
            Self::Standard => RingLayout::default(),
            Self::Fine => RingLayout { radius: 8, coarse_levels: 5, ..RingLayout::default() },
        }
    }

    /// `quality=auto`: fine on a hardware GPU whose device binds [`FINE_BINDING`] bytes of
    /// mesh, standard on a software adapter (a CPU device, or one named as software in its
    /// name or in `described`, the browser's words for it) and on a device that binds less
    /// (a phone's GPU, at WebGPU's default limits).
    pub fn for_adapter(info: &wgpu::AdapterInfo, described: &str, limits: &wgpu::Limits) -> Self {
        let names = format!("{} {described}", info.name).to_lowercase();
        let software = info.device_type == wgpu::DeviceType::Cpu || SOFTWARE_NAMES.iter().any(|s| names.contains(s));
        if !software && Self::Fine.fits(limits) { Self::Fine } else { Self::Standard }
    }

    /// Whether a device with these limits can hold this quality's meshes.
    pub fn fits(self, limits: &wgpu::Limits) -> bool {
        self == Self::Standard || crate::gpu::binding_room(limits) >= FINE_BINDING
    }
}

#[cfg(test)]
mod tests {
    use super::Quality;

    fn adapter(name: &str, device_type: wgpu::DeviceType) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo {
            name: name.into(),
            vendor: 0,
            device: 0,
            device_type,
            device_pci_bus_id: String::new(),
            driver: String::new(),
            driver_info: String::new(),
            backend: wgpu::Backend::Vulkan,
            subgroup_min_size: 0,
            subgroup_max_size: 0,
            transient_saves_memory: None,
            limit_bucket: None,
        }
    }

    #[test]
    fn auto_gives_the_fine_view_to_hardware_gpus_with_room_and_the_standard_one_to_the_rest() {
        use wgpu::DeviceType::{Cpu, DiscreteGpu, IntegratedGpu, Other};
        let roomy = wgpu::Limits { max_storage_buffer_binding_size: 1 << 30, max_buffer_size: 1 << 31, ..wgpu::Limits::default() };
        let pick = |name: &str, kind, described: &str| Quality::for_adapter(&adapter(name, kind), described, &roomy);
        assert_eq!(pick("llvmpipe (LLVM 15.0.6, 256 bits)", Cpu, ""), Quality::Standard);
        // A browser names the adapter in its own words, and the device type may say nothing.
        assert_eq!(pick("", Other, "google swiftshader"), Quality::Standard);
        assert_eq!(pick("Microsoft Basic Render Driver", Other, ""), Quality::Standard);
        assert_eq!(pick("NVIDIA H100", DiscreteGpu, ""), Quality::Fine);
        assert_eq!(pick("", Other, "apple metal-3"), Quality::Fine);
        assert_eq!(pick("Intel(R) Xe Graphics", IntegratedGpu, ""), Quality::Fine);
        // A hardware GPU at WebGPU's default limits (a phone's) cannot hold the fine view's meshes.
        let phone = Quality::for_adapter(&adapter("Mali-G78", IntegratedGpu), "arm valhall", &wgpu::Limits::default());
        assert_eq!(phone, Quality::Standard);
    }

    #[test]
    fn each_quality_is_a_layout_that_nests_and_the_fine_one_has_the_smaller_cells() {
        for q in Quality::ALL {
            assert_eq!(q.layout().check(), Ok(()), "{q:?}");
            assert_eq!(Quality::parse(q.name()), Ok(Some(q)));
        }
        assert!(Quality::Fine.layout().radius >= 2 * Quality::Standard.layout().radius);
        // And sees at least as far.
        assert!(Quality::Fine.layout().reach() >= Quality::Standard.layout().reach());
        assert_eq!(Quality::parse(" auto "), Ok(None));
        assert_eq!(Quality::parse("ultra"), Err(format!("expected {}", Quality::CHOICES)));
    }
}
