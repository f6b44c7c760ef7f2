//! `cargo bench --bench loads`: what a neighbour's data costs to read on the adapter (`WGPU_BACKEND`,
//! `WGPU_ADAPTER_NAME` choose it, as for the gpu engine). Each shader runs one thread per particle of a
//! bar-45k-sized array, 64 iterations a thread, each reading one neighbour `j = i ^ (8 k)` (within 512 of
//! `i`, as a lattice's neighbours are) in one of these ways: no read (the loop and index arithmetic alone,
//! the baseline), one `f32`, one `vec4f`, two `vec4f` of two buffers, three `vec4f` of one buffer (a matrix
//! stored as three rows, like `qmat`), and one `textureLoad` of an `rgba32float` texture. It prints the time
//! per thread and iteration above the baseline, the median of interleaved rounds, and the two costs that fit
//! them: per read (a load instruction) and per further 32-bit component of a read. Figures are printed,
//! never asserted. On Mesa's llvmpipe a storage-buffer read of a non-uniform index is a loop over the SIMD
//! lanes with a bounds check per component (gallivm's `emit_load_mem`), so the pair loops' cost there follows
//! their reads, not their arithmetic (README, "Speed and memory"). Environment: `RINGSPH_BENCH_REPS`
//! (dispatches a round, default 20), `RINGSPH_BENCH_ROUNDS` (default 5).

use ringsph::bench::hardware::Probe;
use wgpu::util::DeviceExt;

/// The shader of one way of reading: `decl` binds `data` (and `data2`), `read` adds the neighbour `j`'s
/// values to `s`.
fn shader(decl: &str, read: &str) -> String {
    format!(
        r#"
{decl}
@group(0) @binding(1) var<storage, read_write> out: array<vec4f>;
@group(0) @binding(2) var<uniform> p: vec4u;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {{
  let i = gid.x;
  if (i >= p.x) {{ return; }}
  var s = vec4f(0.0);
  for (var k = 0u; k < 64u; k++) {{
    let j = i ^ (k << 3u);
    {read}
  }}
  out[i] = s;
}}
"#
    )
}

const BUF4: &str = "@group(0) @binding(0) var<storage, read> data: array<vec4f>;";

fn env(name: &str, default: usize) -> Result<usize, String> {
    std::env::var(name).map_or(Ok(default), |v| v.parse().map_err(|e| format!("{name}={v}: {e}")))
}

fn main() -> Result<(), String> {
    let reps = env("RINGSPH_BENCH_REPS", 20)? as u32;
    let rounds = env("RINGSPH_BENCH_ROUNDS", 5)?;
    let gpu = ringsph::engine::gpu::device::open()?;
    println!("adapter: {}", gpu.describe());
    println!("max uniform binding {} B, max storage binding {} B, {} storage buffers a stage", gpu.limits.max_uniform_buffer_binding_size, gpu.limits.max_storage_buffer_binding_size, gpu.limits.max_storage_buffers_per_shader_stage);
    let d = &gpu.device;
    // 45,056 threads (bar-45k's particles; a multiple of 512, so that `i ^ (8 k)` stays below it).
    let n: u32 = 45_056;
    let width: u32 = 1024;
    let rows = n.div_ceil(width);
    let values: Vec<f32> = (0..3 * width * rows * 4).map(|k| (k % 97) as f32 * 0.01).collect();
    let storage = |label| d.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytemuck::cast_slice(&values), usage: wgpu::BufferUsages::STORAGE });
    let (data, data2) = (storage("data"), storage("data2"));
    let out = d.create_buffer(&wgpu::BufferDescriptor { label: Some("out"), size: n as u64 * 16, usage: wgpu::BufferUsages::STORAGE, mapped_at_creation: false });
    let p = d.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("p"), contents: bytemuck::cast_slice(&[n, width, 0, 0]), usage: wgpu::BufferUsages::UNIFORM });
    let texture = d.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("texture"),
            size: wgpu::Extent3d { width, height: rows, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&values[..(width * rows * 4) as usize]),
    );
    let view = texture.create_view(&Default::default());
    let two = format!("{BUF4}\n@group(0) @binding(3) var<storage, read> data2: array<vec4f>;");
    // (name, reads, 32-bit components, shader, binds data2, binds the texture)
    let ways: Vec<(&str, u32, u32, String, bool, bool)> = vec![
        // The baseline reads `data` once a thread, outside the loop, so that it binds what the others bind.
        ("no read", 0, 0, shader(BUF4, "s += vec4f(f32(j));\n    if (p.z == 1u) { s += data[0]; }"), false, false),
        ("f32", 1, 1, shader("@group(0) @binding(0) var<storage, read> data: array<f32>;", "s.x += data[j];"), false, false),
        ("vec4f", 1, 4, shader(BUF4, "s += data[j];"), false, false),
        ("2 vec4f", 2, 8, shader(&two, "s += data[j] + data2[j];"), true, false),
        ("3 vec4f", 3, 12, shader(BUF4, "s += data[3u * j] + data[3u * j + 1u] + data[3u * j + 2u];"), false, false),
        ("texture", 1, 4, shader("@group(0) @binding(0) var data: texture_2d<f32>;", "s += textureLoad(data, vec2u(j % p.y, j / p.y), 0);"), false, true),
    ];
    let probes: Vec<Probe> = ways
        .iter()
        .map(|(name, _, _, src, with_two, with_texture)| {
            let first = if *with_texture { wgpu::BindingResource::TextureView(&view) } else { data.as_entire_binding() };
            let mut resources = vec![first, out.as_entire_binding(), p.as_entire_binding()];
            if *with_two {
                resources.push(data2.as_entire_binding());
            }
            Probe::new(&gpu, name, src, resources)
        })
        .collect();
    let groups = n.div_ceil(64);
    let time = |probe: &Probe, reps: u32| probe.time(&gpu, groups, reps, None) / reps as f64;
    for probe in &probes {
        time(probe, 2);
    }
    let mut seconds = vec![Vec::new(); ways.len()];
    for _ in 0..rounds {
        for (w, probe) in probes.iter().enumerate() {
            seconds[w].push(time(probe, reps));
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    // ns per thread and iteration.
    let per: Vec<f64> = seconds.iter_mut().map(|s| median(s) * 1e9 / (n as f64 * 64.0)).collect();
    println!("{n} threads x 64 reads, {reps} dispatches a round, median of {rounds} interleaved rounds; ns per thread and read above the loop alone:");
    println!("  {:10} {:>9} {:>11}", "way", "ns", "above");
    for ((name, ..), t) in ways.iter().zip(&per) {
        println!("  {name:10} {t:9.3} {:11.3}", t - per[0]);
    }
    // Least squares of the buffer reads' excess on `a reads + b (components - reads)`.
    let (mut sxx, mut sxy, mut syy, mut sx_t, mut sy_t) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((_, reads, comps, _, _, tex), t) in ways.iter().zip(&per).skip(1) {
        if *tex {
            continue;
        }
        let (x, y, e) = (*reads as f64, (*comps - *reads) as f64, t - per[0]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sx_t += x * e;
        sy_t += y * e;
    }
    let det = sxx * syy - sxy * sxy;
    let a = (sx_t * syy - sy_t * sxy) / det;
    let b = (sxx * sy_t - sxy * sx_t) / det;
    println!("fit of the storage-buffer reads: {a:.3} ns a read + {b:.3} ns a further component");
    Ok(())
}
