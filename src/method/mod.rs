//! Mip methods (DESIGN.md section 3).
pub mod image_space;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    Box,
    Tent,
    Lanczos3,
    BoxIgnore,
    PamBox,
    PamTent,
}
