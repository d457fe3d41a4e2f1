//! `gearsweep devices`: the GPU adapters wgpu can see, with backend, type, driver and the limits
//! that decide batching (storage binding, buffer size, workgroups per dimension).

use gearsweep::integrators::gpu::context::{self, describe_info};
use gearsweep::integrators::gpu::kernel::DEFAULT_WORKGROUP_SIZE;
use gearsweep::integrators::gpu::runner::BatchLimits;

/// Arguments of `gearsweep devices`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Lists the adapters.
pub fn run(_args: Args) -> anyhow::Result<()> {
    let instance = context::instance();
    let adapters = context::adapters(&instance);
    if adapters.is_empty() {
        println!(
            "no GPU adapters found (backends compiled in: Vulkan, Metal, DX12).\n\
             On a headless Linux machine install Mesa's software Vulkan driver (lavapipe):\n  \
             apt-get install -y mesa-vulkan-drivers libvulkan1\n\
             `--backend auto` falls back to the CPU engine."
        );
        return Ok(());
    }
    let chosen = context::select_adapter(&instance, None)
        .ok()
        .map(|a| a.get_info());
    for (i, a) in adapters.iter().enumerate() {
        let info = a.get_info();
        let l = a.limits();
        let f = a.features();
        let compute = a
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS);
        let mark = if chosen.as_ref() == Some(&info) {
            "  [default]"
        } else {
            ""
        };
        println!("[{i}] {}{mark}", describe_info(&info));
        println!(
            "    backend {:?}, type {:?}, vendor 0x{:04x}, device 0x{:04x}, compute shaders: {}",
            info.backend,
            info.device_type,
            info.vendor,
            info.device,
            if compute { "yes" } else { "no" }
        );
        println!(
            "    max storage binding {} MiB, max buffer {} MiB, workgroups/dim {}, invocations/workgroup {}, workgroup x {}",
            l.max_storage_buffer_binding_size >> 20,
            l.max_buffer_size >> 20,
            l.max_compute_workgroups_per_dimension,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroup_size_x
        );
        let bl = BatchLimits::from_device(&l, DEFAULT_WORKGROUP_SIZE);
        println!(
            "    lanes per batch {} (workgroup {}), SHADER_F64: {}, TIMESTAMP_QUERY: {}",
            bl.lanes_per_batch(),
            DEFAULT_WORKGROUP_SIZE,
            if f.contains(wgpu::Features::SHADER_F64) {
                "yes"
            } else {
                "no"
            },
            if f.contains(wgpu::Features::TIMESTAMP_QUERY) {
                "yes"
            } else {
                "no"
            }
        );
    }
    Ok(())
}
