//! pamip's integration tests: one binary (so the test build links pamip, wgpu and Basis
//! Universal once), one module per area. Every mesh and texture is generated here
//! ([`common`]); the shared real assets are only read by the tests that say so, which skip
//! with a message when they are missing.
//!
//! | module | what it checks |
//! | --- | --- |
//! | `methods`, `least_squares`, `channels`, `robustness`, `gutters` | the methods' properties (constants stay constant, optimality, bounds, gutters; own gutters through the chain stage), on generated meshes |
//! | `load`, `write`, `encode`, `codec_options` | loaders, writers, encoders and their options |
//! | `cli`, `determinism`, `limits` | the binary's commands, byte-identical outputs for any thread count, the memory model against the real heap |
//! | `asset`, `batch` | `pamip gltf` and `pamip batch` |
//! | `texture_transform`, `material_extensions`, `texel_density` | real glTF assets: `KHR_texture_transform` against twins, every material extension's texture, `pamip inspect` and `--max-texel-density` |
//! | `eval`, `render`, `eval_corpus` | the evaluation, the renderers, the frozen content corpus |
//! | `hostile_inputs`, `hostile_assets`, `hostile_eval` | hostile inputs through the binary: one-line errors, nothing written, inputs untouched |

/// The heap is counted (for `limits`, which runs alone in a child process of this binary).
#[global_allocator]
static ALLOC: pamip::alloc::Counting<std::alloc::System> =
    pamip::alloc::Counting(std::alloc::System);

mod common;

mod asset;
mod batch;
mod channels;
mod cli;
mod codec_options;
mod determinism;
mod encode;
mod eval;
mod eval_corpus;
mod gutters;
mod hostile_assets;
mod hostile_eval;
mod hostile_inputs;
mod least_squares;
mod limits;
mod load;
mod material_extensions;
mod methods;
mod render;
mod robustness;
mod texel_density;
mod texture_transform;
mod write;
