//! `fmuResourceLocation`: RFC 3986 `file:` URIs to paths.

use std::path::PathBuf;

/// The path of a `file:` URI: `file:///abs/path`, `file://localhost/abs/path` or `file:/abs/path`, percent-decoded,
/// with or without a trailing slash. Any other URI gives `None`.
pub fn file_uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // An authority follows: empty or "localhost" (anything else is a remote host).
        let slash = after.find('/')?;
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        &after[slash..]
    } else {
        rest
    };
    if !path.starts_with('/') {
        return None;
    }
    let bytes = percent_decode(path)?;
    let s = String::from_utf8(bytes).ok()?;
    let trimmed = if s.len() > 1 { s.trim_end_matches('/') } else { &s };
    Some(PathBuf::from(trimmed))
}

fn percent_decode(s: &str) -> Option<Vec<u8>> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_forms_importers_use() {
        let cases = [
            ("file:///tmp/x/resources", Some("/tmp/x/resources")),
            ("file:///tmp/x/resources/", Some("/tmp/x/resources")),
            ("file:/tmp/x/resources", Some("/tmp/x/resources")),
            ("file://localhost/tmp/a%20b", Some("/tmp/a b")),
            ("file://remote/tmp", None),
            ("http://example.org/x", None),
            ("file:///tmp/%zz", None),
        ];
        for (uri, want) in cases {
            assert_eq!(file_uri_to_path(uri), want.map(PathBuf::from), "{uri}");
        }
    }
}
