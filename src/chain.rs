//! A mip chain: level 0 (the input) and the levels a method computed from it.

use crate::image::Image;

#[derive(Clone, Debug)]
pub struct MipChain {
    /// `levels[0]` is the input; `levels[l]` has the size of DESIGN.md section 2.
    pub levels: Vec<Image>,
}
