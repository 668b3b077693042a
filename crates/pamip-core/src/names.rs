//! The names of option values (`--color srgb`, `--edge clamp`, `--codec uastc`, ...): one table
//! per type gives its `Display`, its `FromStr` and the one-line message for a name it does not
//! know, `unknown <what> '<name>' (expected ...)`.

/// How the message for an unknown name lists the names it expected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expected {
    /// `expected one of: a, b, c`
    OneOf,
    /// `expected a or b`, `expected a, b or c`
    Or,
}

/// The value of `all` whose `name` is `s`, or the message naming `what` (`colour space`,
/// `method`) and listing the names of `all` in their order.
pub fn parse<T: Copy>(
    s: &str,
    all: &[T],
    name: impl Fn(T) -> &'static str,
    what: &str,
    expected: Expected,
) -> Result<T, String> {
    if let Some(&v) = all.iter().find(|&&v| name(v) == s) {
        return Ok(v);
    }
    let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
    let list = match (expected, names.split_last()) {
        (Expected::Or, Some((last, rest))) if !rest.is_empty() => {
            format!("{} or {last}", rest.join(", "))
        }
        (Expected::Or, _) => names.join(""),
        (Expected::OneOf, _) => format!("one of: {}", names.join(", ")),
    };
    Err(format!("unknown {what} '{s}' (expected {list})"))
}

/// Gives a fieldless enum its table of names: `ALL` and `NAMES` (in the table's order),
/// `name()`, and `Display` and `FromStr` through them ([`parse`] for the message). Without a
/// table, `Display` and `FromStr` through the type's own `ALL` and `name()`.
///
/// ```
/// #[derive(Clone, Copy, Debug, PartialEq)]
/// enum Shade { Light, Dark }
/// pamip_core::named_values!(Shade, "shade", Or, [Light = "light", Dark = "dark"]);
///
/// assert_eq!(Shade::NAMES, ["light", "dark"]);
/// assert_eq!("dark".parse::<Shade>(), Ok(Shade::Dark));
/// assert_eq!(Shade::Light.to_string(), "light");
/// assert_eq!(
///     "dim".parse::<Shade>(),
///     Err("unknown shade 'dim' (expected light or dark)".to_string())
/// );
/// ```
#[macro_export]
macro_rules! named_values {
    ($ty:ident, $what:literal, $expected:ident, [$($variant:ident = $name:literal),+ $(,)?]) => {
        impl $ty {
            /// Every value, in the order of [`Self::NAMES`].
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];
            /// The names, as `Display` writes them and `FromStr` reads them.
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];

            /// The value's name.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }

        $crate::named_values!($ty, $what, $expected);
    };
    ($ty:ident, $what:literal, $expected:ident) => {
        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> ::std::result::Result<Self, String> {
                $crate::names::parse(
                    s,
                    &$ty::ALL,
                    $ty::name,
                    $what,
                    $crate::names::Expected::$expected,
                )
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_the_names_as_asked() {
        let all = ["a", "b", "c"];
        let name = |s: &'static str| s;
        assert_eq!(parse("b", &all, name, "x", Expected::Or), Ok("b"));
        assert_eq!(
            parse("d", &all, name, "x", Expected::Or),
            Err("unknown x 'd' (expected a, b or c)".to_string())
        );
        assert_eq!(
            parse("d", &all[..2], name, "x", Expected::Or),
            Err("unknown x 'd' (expected a or b)".to_string())
        );
        assert_eq!(
            parse("d", &all, name, "x y", Expected::OneOf),
            Err("unknown x y 'd' (expected one of: a, b, c)".to_string())
        );
    }
}
