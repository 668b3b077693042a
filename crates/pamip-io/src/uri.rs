//! URIs of glTF assets: the one decoder of data URIs (base64 or percent-encoded), of
//! percent-encoded file URIs, and the encoder of the relative URIs pamip writes.

/// The bytes of a data URI (after `data:`): base64 or percent-encoded.
pub fn decode_data_uri(rest: &str) -> std::result::Result<Vec<u8>, String> {
    let (meta, data) = rest
        .split_once(',')
        .ok_or_else(|| "malformed data URI (no ',')".to_string())?;
    if meta.ends_with(";base64") {
        base64_decode(data).map_err(|e| format!("the data URI does not decode as base64: {e}"))
    } else {
        Ok(percent_decode(data))
    }
}

/// `%XX` sequences to bytes; anything else as it is.
pub fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// Standard or URL-safe base64, padding optional; whitespace is skipped.
pub fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    let mut padding = 0usize;
    for (pos, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding += 1;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => continue,
            _ => {
                return Err(format!(
                    "invalid character '{}' at offset {pos}",
                    c.escape_ascii()
                ))
            }
        };
        if padding > 0 {
            return Err(format!("data after '=' padding at offset {pos}"));
        }
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err("truncated data (a single character left over)".to_string());
    }
    Ok(out)
}

/// Percent-encodes what a relative URI reference cannot hold as it is.
pub fn encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~/!$&'()*+,;=:@".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8h").unwrap(), b"hello!");
        assert_eq!(base64_decode("").unwrap(), b"");
        assert_eq!(base64_decode("/+8=").unwrap(), [0xff, 0xef]);
        assert!(base64_decode("a").is_err());
        assert!(base64_decode("aGV*").is_err());
        assert!(base64_decode("aG==VsbG8").is_err());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.png"), b"a b.png");
        assert_eq!(percent_decode("100%"), b"100%");
        assert_eq!(percent_decode("%4"), b"%4");
        assert_eq!(percent_decode("%zz"), b"%zz");
        assert_eq!(percent_decode("%41"), b"A");
    }

    #[test]
    fn encoding() {
        assert_eq!(encode("my tex.png"), "my%20tex.png");
        assert_eq!(
            percent_decode(&encode("a b/ü%.png")),
            "a b/ü%.png".as_bytes()
        );
    }
}
