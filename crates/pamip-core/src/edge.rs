//! Edge modes: how texture coordinates outside `[0, 1]` and the taps beyond the border behave
//! (docs/design.md section 2). The same mode builds the levels and renders them.

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeMode {
    /// GL_REPEAT: indices wrap, basis functions are periodic.
    #[default]
    Repeat,
    /// GL_CLAMP_TO_EDGE: positions clamp to the outer texel centres.
    Clamp,
    /// GL_MIRRORED_REPEAT: the texture is reflected at every border.
    Mirror,
}

crate::named_values!(
    EdgeMode,
    "edge mode",
    OneOf,
    [Repeat = "repeat", Clamp = "clamp", Mirror = "mirror"]
);

impl EdgeMode {
    /// Maps any integer texel index to one inside `0..n` (image-space filters and taps).
    pub fn index(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let j = match self {
            EdgeMode::Repeat => i.rem_euclid(n),
            EdgeMode::Clamp => i.clamp(0, n - 1),
            EdgeMode::Mirror => {
                let p = i.rem_euclid(2 * n);
                if p < n {
                    p
                } else {
                    2 * n - 1 - p
                }
            }
        };
        j as usize
    }
}

/// The edge mode along each texture axis (glTF samplers may set wrapS and wrapT apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct Edges {
    pub u: EdgeMode,
    pub v: EdgeMode,
}

impl Edges {
    pub fn both(mode: EdgeMode) -> Self {
        Edges { u: mode, v: mode }
    }
}

impl From<EdgeMode> for Edges {
    fn from(mode: EdgeMode) -> Self {
        Edges::both(mode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_matches_gl_rules() {
        let n = 4;
        let r: Vec<usize> = (-5..9).map(|i| EdgeMode::Repeat.index(i, n)).collect();
        assert_eq!(r, [3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]);
        let c: Vec<usize> = (-2..6).map(|i| EdgeMode::Clamp.index(i, n)).collect();
        assert_eq!(c, [0, 0, 0, 1, 2, 3, 3, 3]);
        let m: Vec<usize> = (-4..10).map(|i| EdgeMode::Mirror.index(i, n)).collect();
        assert_eq!(m, [3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0, 1]);
    }
}
