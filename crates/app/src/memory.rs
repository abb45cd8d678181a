//! Giving freed memory back to the system. The GPU driver (Mesa's lavapipe on a machine
//! without a GPU) and libtorch allocate through the C allocator; glibc keeps what they free
//! in its arenas (a texture's 5.8 MB buffers are reused, never returned), so the resident
//! size climbed with every sample shown. Rust's own allocations go through mimalloc,
//! which returns freed pages by itself.

/// The GPU's memory in small blocks (8 to 64 MB, not wgpu's default 128 to 256 MB): the
/// textures of one sample are a few 5.8 MB images, and blocks sized for a game kept
/// hundreds of MB that the next sample's textures only partly reused.
pub fn wgpu_options() -> eframe::egui_wgpu::WgpuConfiguration {
    use eframe::egui_wgpu::{WgpuConfiguration, WgpuSetup, WgpuSetupCreateNew, wgpu};
    let mut setup = WgpuSetupCreateNew::without_display_handle();
    let base = std::sync::Arc::clone(&setup.device_descriptor);
    setup.device_descriptor = std::sync::Arc::new(move |adapter| wgpu::DeviceDescriptor {
        memory_hints: wgpu::MemoryHints::MemoryUsage,
        ..base(adapter)
    });
    WgpuConfiguration {
        wgpu_setup: WgpuSetup::CreateNew(setup),
        ..eframe::NativeOptions::default().wgpu_options
    }
}

/// Sets the C allocator up for the window: large blocks (a texture, an upload buffer,
/// a tensor) mapped on their own and unmapped when freed, and few arenas.
pub fn tune_c_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's allocation parameters; called before the
    // window's threads start.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 10);
        libc::mallopt(libc::M_ARENA_MAX, 4);
    }
}

/// Returns the C allocator's free memory to the system (after a sample's textures and
/// buffers were freed); a few milliseconds, once per sample shown.
pub fn release_freed() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only releases free memory; it is safe from any thread.
    unsafe {
        libc::malloc_trim(0);
    }
}
