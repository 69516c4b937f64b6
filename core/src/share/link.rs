//! Capability links: `http://HOST:PORT/#world=ID&key=TOKEN`. The link is the access — an edit
//! token or a view token — so its secret rides in the fragment, which a browser never sends and
//! a proxy never logs; a client shows it to the server in its first message or in a header.

use std::fmt;

/// Bytes of a world id: 64 random bits, as hex.
pub const WORLD_ID_LEN: usize = 16;
/// Bytes of a token: 128 random bits, as hex.
pub const TOKEN_LEN: usize = 32;

/// A link to a world on a server.
#[derive(Clone, PartialEq, Eq)]
pub struct ShareLink {
    /// `http://host:port` (or https), without a trailing slash.
    pub server: String,
    pub world: String,
    pub token: String,
}

// The token is a secret: debug output never shows it.
impl fmt::Debug for ShareLink {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ShareLink").field("server", &self.server).field("world", &self.world).finish_non_exhaustive()
    }
}

/// Why text is not a link to a shared world; each reads as the end of "the link …".
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LinkError {
    #[error("does not start with http:// or https://")]
    Scheme,
    #[error("names no server")]
    NoHost,
    #[error("has no `#world=…&key=…` part (copy the whole link)")]
    NoFragment,
    #[error("has a world id that is not {WORLD_ID_LEN} hex digits")]
    BadWorld,
    #[error("has a key that is not {TOKEN_LEN} hex digits")]
    BadKey,
}

/// Whether `s` is `len` lower-case hex digits.
pub fn is_hex(s: &str, len: usize) -> bool {
    s.len() == len && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

impl ShareLink {
    pub fn parse(text: &str) -> Result<Self, LinkError> {
        let text = text.trim();
        let rest = text.strip_prefix("http://").or_else(|| text.strip_prefix("https://")).ok_or(LinkError::Scheme)?;
        let scheme = &text[..text.len() - rest.len()];
        let (before, fragment) = rest.split_once('#').ok_or(LinkError::NoFragment)?;
        let host = before.split(['/', '?']).next().unwrap_or_default();
        if host.is_empty() {
            return Err(LinkError::NoHost);
        }
        let field = |name: &str| fragment.split('&').find_map(|kv| kv.strip_prefix(name).and_then(|v| v.strip_prefix('=')));
        let (world, token) = match (field("world"), field("key")) {
            (Some(w), Some(k)) => (w, k),
            _ => return Err(LinkError::NoFragment),
        };
        if !is_hex(world, WORLD_ID_LEN) {
            return Err(LinkError::BadWorld);
        }
        if !is_hex(token, TOKEN_LEN) {
            return Err(LinkError::BadKey);
        }
        Ok(Self { server: format!("{scheme}{host}"), world: world.into(), token: token.into() })
    }

    /// The link as text (the page at the server's root opens it).
    pub fn url(&self) -> String {
        format!("{}/#world={}&key={}", self.server, self.world, self.token)
    }

    /// The server's live endpoint, as a WebSocket URL.
    pub fn live_url(&self) -> String {
        let ws = self.server.replacen("https://", "wss://", 1).replacen("http://", "ws://", 1);
        format!("{ws}/api/live")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: &str = "0123456789abcdef";
    const K: &str = "00112233445566778899aabbccddeeff";

    #[test]
    fn a_link_round_trips_and_keeps_its_key_out_of_debug_output() {
        let link = ShareLink::parse(&format!("http://127.0.0.1:8090/#world={W}&key={K}")).expect("parses");
        assert_eq!((link.server.as_str(), link.world.as_str(), link.token.as_str()), ("http://127.0.0.1:8090", W, K));
        assert_eq!(ShareLink::parse(&link.url()), Ok(link.clone()));
        assert_eq!(link.live_url(), "ws://127.0.0.1:8090/api/live");
        assert!(!format!("{link:?}").contains(K));
        let https = ShareLink::parse(&format!("https://strata.example/app/?x=1#key={K}&world={W}")).expect("parses");
        assert_eq!(https.live_url(), "wss://strata.example/api/live");
    }

    #[test]
    fn bad_links_say_what_is_wrong() {
        let cases = [
            ("ftp://h/#world=0&key=0", LinkError::Scheme),
            ("w.strata", LinkError::Scheme),
            (&format!("http:///#world={W}&key={K}") as &str, LinkError::NoHost),
            ("http://h:1/", LinkError::NoFragment),
            (&format!("http://h/#world={W}"), LinkError::NoFragment),
            (&format!("http://h/#world=xyz&key={K}"), LinkError::BadWorld),
            (&format!("http://h/#world={W}&key={}", &K[1..]), LinkError::BadKey),
            (&format!("http://h/#world={W}&key={}", K.to_uppercase()), LinkError::BadKey),
        ];
        for (text, expected) in cases {
            assert_eq!(ShareLink::parse(text), Err(expected), "{text}");
        }
    }
}
