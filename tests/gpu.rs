//! The GPU context: a device that several apps draw with (a web page's instances share one)
//! tells each of them about its errors.

mod common;

use strata::gpu::{DeviceErrors, Gpu};

/// A buffer WebGPU refuses (mapped for reading, yet also storage): an uncaptured error.
fn refused_buffer(gpu: &Gpu) {
    let _refused = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("refused on purpose"),
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    gpu.wait().expect("the device waits");
}

#[test]
fn every_app_sharing_a_device_hears_its_errors_and_a_gone_one_does_not_hold_them() {
    let own = common::gpu();
    let errors = DeviceErrors::listen(&own.device);
    let share = || Gpu::sharing(own.device.clone(), own.queue.clone(), own.info.clone(), &errors);
    let (left, right, gone) = (share(), share(), share());
    drop(gone);
    refused_buffer(&left);
    let (heard_left, heard_right) = (left.errors.take(), right.errors.take());
    assert_eq!(heard_left.len(), 1, "{heard_left:?}");
    assert!(heard_left[0].contains("refused on purpose"), "{heard_left:?}");
    assert_eq!(heard_right, heard_left, "the other app hears the same error");

    // One that joins later hears what comes after, and nothing from before.
    let late = share();
    assert!(late.errors.take().is_empty());
    refused_buffer(&right);
    assert_eq!(late.errors.take().len(), 1);
    assert_eq!(left.errors.take().len(), 1);
}
