// fracture_reset.wgsl: the end of the fracture pass run alone (gpu::fracture), one thread after
// renormalise.wgsl: empties the failure and touched lists and sets both indirect dispatches back to zero
// workgroups (their `y`, `z` stay 1), for the next stress pass. A shader of its own: a dispatch may not bind
// `fail_args` as storage while it is its indirect argument, as it is of fracture.wgsl's entries. In a step,
// the position pass's first thread does the same (position.wgsl), a dispatch less.

@group(0) @binding(0) var<storage, read_write> fail_list: array<u32>;
@group(0) @binding(1) var<storage, read_write> fail_args: array<u32>;
@group(0) @binding(2) var<storage, read_write> touch_list: array<u32>;
@group(0) @binding(3) var<storage, read_write> touch_args: array<u32>;

@compute @workgroup_size(1)
fn main() {
    fail_list[0] = 0u;
    fail_args[0] = 0u;
    touch_list[0] = 0u;
    touch_args[0] = 0u;
}
