//! A second, independent sampler: the same scene drawn through `wgpu` on whatever adapter exists
//! (a real GPU through Vulkan or GL, or Mesa's llvmpipe through GL headless), with the chain
//! uploaded as a real mip-mapped texture and sampled by the adapter's own trilinear (or
//! anisotropic) sampler.
//!
//! What the GPU does here that the software renderer does its own way: rasterization and
//! perspective-correct interpolation (in `f32`), the UV derivatives (finite differences over 2x2
//! pixel quads instead of the exact Jacobian), the level-of-detail formula and the anisotropic
//! footprint (implementation-defined approximations the extension allows), the filter weights'
//! fixed-point precision, and the sRGB decode. The chain itself is the stored one: 8-bit sRGB
//! data as `Rgba8UnormSrgb` (the GPU decodes before filtering, as for a shipped texture),
//! 8-bit linear as `Rgba8Unorm`, 16-bit and float data as `Rgba32Float` where the adapter can
//! filter it, else `Rgba16Float`.
//!
//! Vertices are transformed on the CPU in `f64` by the same camera as the software renderer and
//! given to the GPU as clip coordinates. Every pixel the GPU covers is marked in a second
//! target; a [`Render`]'s `mask` is that coverage.

use glam::DVec3;

use super::camera::Camera;
use super::Render;
use crate::color::{linear_to_srgb, ColorSpace};
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::mesh::Mesh;
use crate::texture::{BitDepth, StoredFormat};

const SHADER: &str = r#"
struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) uv: vec2<f32>,
};
@vertex
fn vs(@location(0) pos: vec4<f32>, @location(1) uv: vec2<f32>) -> VOut {
    var o: VOut;
    o.pos = pos;
    o.uv = uv;
    return o;
}
@group(0) @binding(0) var tex: texture_2d<f32>;
@group(0) @binding(1) var samp: sampler;
struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) cover: vec4<f32>,
};
@fragment
fn fs(i: VOut) -> FOut {
    var o: FOut;
    o.color = textureSample(tex, samp, i.uv);
    o.cover = vec4<f32>(1.0, 0.0, 0.0, 1.0);
    return o;
}
"#;

fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Usage(format!("GPU renderer: {what}: {e}"))
}

/// A mip chain uploaded as one mip-mapped texture.
pub struct GpuTexture {
    view: wgpu::TextureView,
    edges: Edges,
    /// Channels of the source images.
    channels: usize,
}

/// A `wgpu` device with the pipeline, the mesh and the render targets of one image size.
pub struct GpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    mesh: Vec<[DVec3; 3]>,
    uvs: Vec<[f32; 2]>,
    vertices: wgpu::Buffer,
    width: usize,
    height: usize,
    color_format: wgpu::TextureFormat,
    float32_filterable: bool,
    info: String,
}

fn address(m: EdgeMode) -> wgpu::AddressMode {
    match m {
        EdgeMode::Repeat => wgpu::AddressMode::Repeat,
        EdgeMode::Clamp => wgpu::AddressMode::ClampToEdge,
        EdgeMode::Mirror => wgpu::AddressMode::MirrorRepeat,
    }
}

/// `f32` -> IEEE half (round to nearest even), for `Rgba16Float` uploads.
fn f16_bits(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = (man | 0x80_0000) >> (1 - e);
        let half = m >> 13;
        let rest = m & 0x1fff;
        let round = (rest > 0x1000 || (rest == 0x1000 && half & 1 == 1)) as u32;
        return sign | (half + round) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rest = man & 0x1fff;
    let round = (rest > 0x1000 || (rest == 0x1000 && half & 1 == 1)) as u32;
    sign | (half + round) as u16
}

/// IEEE half -> `f32`.
fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let man = (h & 0x3ff) as f32;
    match exp {
        0 => sign * man * 2f32.powi(-24),
        0x1f => {
            if man == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        _ => sign * (1.0 + man / 1024.0) * 2f32.powi(exp - 15),
    }
}

impl GpuRenderer {
    /// Finds an adapter (`WGPU_BACKEND` may choose the backends; default Vulkan and GL), and
    /// prepares `mesh` for `width x height` renders. Fails when no adapter exists.
    pub fn new(mesh: &Mesh, width: usize, height: usize) -> Result<GpuRenderer> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends =
            wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN | wgpu::Backends::GL);
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| gpu_err("no adapter", e))?;
        let ai = adapter.get_info();
        let info = format!("{} ({:?}, {})", ai.name, ai.backend, ai.driver_info);
        let float32_filterable = adapter
            .features()
            .contains(wgpu::Features::FLOAT32_FILTERABLE);
        let required_features = if float32_filterable {
            wgpu::Features::FLOAT32_FILTERABLE
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("pamip"),
            required_features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err("no device", e))?;
        let renderable = |f: wgpu::TextureFormat| {
            adapter
                .get_texture_format_features(f)
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
        };
        let color_format = [
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureFormat::Rgba16Float,
        ]
        .into_iter()
        .find(|&f| renderable(f))
        .unwrap_or(wgpu::TextureFormat::Rgba8Unorm);

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("pamip"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("pamip"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("pamip"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("pamip"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x2],
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[
                    Some(wgpu::ColorTargetState {
                        format: color_format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: wgpu::TextureFormat::Rgba8Unorm,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });
        let n = mesh.triangles.len() * 3;
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pamip vertices"),
            size: (n.max(1) * 24) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(GpuRenderer {
            device,
            queue,
            pipeline,
            layout,
            mesh: mesh.triangles.iter().map(|t| t.pos).collect(),
            uvs: mesh
                .triangles
                .iter()
                .flat_map(|t| t.uv.map(|u| [u.x as f32, u.y as f32]))
                .collect(),
            vertices,
            width,
            height,
            color_format,
            float32_filterable,
            info,
        })
    }

    /// The adapter: name, backend and driver.
    pub fn adapter_info(&self) -> &str {
        &self.info
    }

    /// Uploads a chain (working values; `format` and `color` say how it is stored) as one
    /// mip-mapped texture sampled with the edge modes `edges`.
    pub fn upload(
        &self,
        levels: &[Image],
        edges: Edges,
        format: StoredFormat,
        color: ColorSpace,
    ) -> Result<GpuTexture> {
        let l0 = &levels[0];
        let c = l0.channels;
        if !(1..=4).contains(&c) {
            return Err(Error::Usage(format!("GPU renderer: {c} channels")));
        }
        let tf = match (format.depth, color) {
            (BitDepth::U8, ColorSpace::Srgb) => wgpu::TextureFormat::Rgba8UnormSrgb,
            (BitDepth::U8, ColorSpace::Linear) => wgpu::TextureFormat::Rgba8Unorm,
            _ if self.float32_filterable => wgpu::TextureFormat::Rgba32Float,
            _ => wgpu::TextureFormat::Rgba16Float,
        };
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("pamip chain"),
            size: wgpu::Extent3d {
                width: l0.width as u32,
                height: l0.height as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: tf,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (l, img) in levels.iter().enumerate() {
            // RGBA in working values: grey goes to R, G and B; missing alpha is 1.
            let rgba = |p: usize| -> [f32; 4] {
                let t = &img.data[p * c..(p + 1) * c];
                match c {
                    1 => [t[0], t[0], t[0], 1.0],
                    2 => [t[0], t[0], t[0], t[1]],
                    3 => [t[0], t[1], t[2], 1.0],
                    _ => [t[0], t[1], t[2], t[3]],
                }
            };
            let n = img.width * img.height;
            let (bytes, bpp): (Vec<u8>, usize) = match tf {
                wgpu::TextureFormat::Rgba8UnormSrgb | wgpu::TextureFormat::Rgba8Unorm => {
                    let srgb = tf == wgpu::TextureFormat::Rgba8UnormSrgb;
                    let b = (0..n)
                        .flat_map(|p| {
                            let v = rgba(p);
                            [0, 1, 2, 3].map(|k| {
                                let x = if srgb && k < 3 {
                                    linear_to_srgb(v[k].clamp(0.0, 1.0))
                                } else {
                                    v[k]
                                };
                                crate::write::quantize_u8(x)
                            })
                        })
                        .collect();
                    (b, 4)
                }
                wgpu::TextureFormat::Rgba32Float => (
                    (0..n)
                        .flat_map(|p| rgba(p).into_iter().flat_map(|x| x.to_le_bytes()))
                        .collect(),
                    16,
                ),
                _ => (
                    (0..n)
                        .flat_map(|p| rgba(p).into_iter().flat_map(|x| f16_bits(x).to_le_bytes()))
                        .collect(),
                    8,
                ),
            };
            self.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: l as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                &bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some((img.width * bpp) as u32),
                    rows_per_image: Some(img.height as u32),
                },
                wgpu::Extent3d {
                    width: img.width as u32,
                    height: img.height as u32,
                    depth_or_array_layers: 1,
                },
            );
        }
        Ok(GpuTexture {
            view: texture.create_view(&Default::default()),
            edges,
            channels: c,
        })
    }

    /// Draws the mesh seen by `camera` (which must have this renderer's size) with `tex`,
    /// sampled trilinearly (`max_aniso <= 1`) or anisotropically (up to 16x). The colours are
    /// the sampler's linear-light results, in the channels of the uploaded chain.
    pub fn render(&self, camera: &Camera, tex: &GpuTexture, max_aniso: u32) -> Result<Render> {
        if (camera.width, camera.height) != (self.width, self.height) {
            return Err(Error::Usage(format!(
                "GPU renderer made for {}x{}, camera is {}x{}",
                self.width, self.height, camera.width, camera.height
            )));
        }
        let (w, h) = (self.width, self.height);
        let to_cam = camera.transform();
        let f = camera.focal();
        let cams: Vec<DVec3> = self.mesh.iter().flat_map(|t| t.map(&to_cam)).collect();
        let dmin = cams
            .iter()
            .map(|c| -c.z)
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let dmax = cams.iter().map(|c| -c.z).fold(0.0, f64::max);
        let near = (0.5 * dmin)
            .max(1e-4 * camera.distance())
            .min(camera.distance());
        let far = (2.0 * dmax).max(2.0 * near);
        let (sx, sy) = (2.0 * f / w as f64, 2.0 * f / h as f64);
        let mut vbytes = Vec::with_capacity(cams.len() * 24);
        for (c, uv) in cams.iter().zip(&self.uvs) {
            // Right-handed perspective to depth [0, 1] (glam's perspective_rh).
            let clip = [
                sx * c.x,
                sy * c.y,
                c.z * far / (near - far) + near * far / (near - far),
                -c.z,
            ];
            for v in clip {
                vbytes.extend_from_slice(&(v as f32).to_le_bytes());
            }
            vbytes.extend_from_slice(&uv[0].to_le_bytes());
            vbytes.extend_from_slice(&uv[1].to_le_bytes());
        }
        if !vbytes.is_empty() {
            self.queue.write_buffer(&self.vertices, 0, &vbytes);
        }
        let aniso = max_aniso.clamp(1, 16) as u16;
        let sampler = self.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("pamip"),
            address_mode_u: address(tex.edges.u),
            address_mode_v: address(tex.edges.v),
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            lod_min_clamp: 0.0,
            lod_max_clamp: 32.0,
            compare: None,
            anisotropy_clamp: aniso,
            border_color: None,
        });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("pamip"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&tex.view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });
        let extent = wgpu::Extent3d {
            width: w as u32,
            height: h as u32,
            depth_or_array_layers: 1,
        };
        let target = |format, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("pamip target"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let rt = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color = target(self.color_format, rt);
        let cover = target(wgpu::TextureFormat::Rgba8Unorm, rt);
        let depth = target(
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let (cv, vv, dv) = (
            color.create_view(&Default::default()),
            cover.create_view(&Default::default()),
            depth.create_view(&Default::default()),
        );
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let attach = |view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("pamip"),
                color_attachments: &[attach(&cv), attach(&vv)],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &dv,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.draw(0..cams.len() as u32, 0..1);
        }
        let cbpp = self.color_format.block_copy_size(None).unwrap_or(4) as usize;
        let readback = |enc: &mut wgpu::CommandEncoder, tex: &wgpu::Texture, bpp: usize| {
            let row = (w * bpp).div_ceil(256) * 256;
            let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pamip readback"),
                size: (row * h) as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buf,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(row as u32),
                        rows_per_image: Some(h as u32),
                    },
                },
                extent,
            );
            (buf, row)
        };
        let (cbuf, crow) = readback(&mut enc, &color, cbpp);
        let (vbuf, vrow) = readback(&mut enc, &cover, 4);
        self.queue.submit([enc.finish()]);
        let map = |buf: &wgpu::Buffer| -> Result<Vec<u8>> {
            let (tx, rx) = std::sync::mpsc::channel();
            buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| gpu_err("poll", e))?;
            rx.recv()
                .map_err(|e| gpu_err("map", e))?
                .map_err(|e| gpu_err("map", e))?;
            let data = buf
                .slice(..)
                .get_mapped_range()
                .map_err(|e| gpu_err("map", e))?
                .to_vec();
            buf.unmap();
            Ok(data)
        };
        let cdata = map(&cbuf)?;
        let vdata = map(&vbuf)?;
        let c = tex.channels;
        let mut out = Render {
            width: w,
            height: h,
            channels: c,
            color: vec![0.0; w * h * c],
            mask: vec![false; w * h],
            lod: vec![f32::NAN; w * h],
        };
        let read = |p: &[u8], k: usize| -> f32 {
            match self.color_format {
                wgpu::TextureFormat::Rgba32Float => {
                    f32::from_le_bytes([p[4 * k], p[4 * k + 1], p[4 * k + 2], p[4 * k + 3]])
                }
                wgpu::TextureFormat::Rgba16Float => {
                    f16_to_f32(u16::from_le_bytes([p[2 * k], p[2 * k + 1]]))
                }
                _ => p[k] as f32 / 255.0,
            }
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if vdata[y * vrow + 4 * x] < 128 {
                    continue;
                }
                out.mask[i] = true;
                let px = &cdata[y * crow + x * cbpp..y * crow + (x + 1) * cbpp];
                let v = [read(px, 0), read(px, 1), read(px, 2), read(px, 3)];
                let dst = &mut out.color[i * c..(i + 1) * c];
                match c {
                    1 => dst[0] = v[0],
                    2 => {
                        dst[0] = v[0];
                        dst[1] = v[3];
                    }
                    3 => dst.copy_from_slice(&v[..3]),
                    _ => dst.copy_from_slice(&v),
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_round_trip() {
        for x in [0.0f32, 1.0, 0.5, 0.333_333, 1e-5, 65504.0, -2.25] {
            let y = f16_to_f32(f16_bits(x));
            assert!((x - y).abs() <= x.abs() * 1e-3 + 1e-7, "{x} {y}");
        }
    }
}
