//! Capability tokens: 128 bits from the OS's random source, handed out once in a link and kept
//! only as their SHA-256, so that the database alone opens no world. A token shown is hashed and
//! compared in constant time.

use sha2::{Digest, Sha256};
use strata_core::share::link::{TOKEN_LEN, WORLD_ID_LEN, is_hex};
use subtle::ConstantTimeEq;

#[derive(Debug, thiserror::Error)]
#[error("the operating system's random source failed: {0}")]
pub struct RandomError(String);

fn random_hex(bytes: usize) -> Result<String, RandomError> {
    let mut buf = vec![0u8; bytes];
    getrandom::fill(&mut buf).map_err(|e| RandomError(e.to_string()))?;
    Ok(buf.iter().map(|b| format!("{b:02x}")).collect())
}

/// A new world id (64 random bits as hex: not a secret, only unique).
pub fn world_id() -> Result<String, RandomError> {
    random_hex(WORLD_ID_LEN / 2)
}

/// A new token (128 random bits as hex).
pub fn token() -> Result<String, RandomError> {
    random_hex(TOKEN_LEN / 2)
}

/// What the database keeps of a token.
pub fn hash(token: &str) -> Vec<u8> {
    Sha256::digest(token.as_bytes()).to_vec()
}

/// Whether `token` is the one whose hash is `stored`, in time that does not depend on where
/// they differ. A token of the wrong shape is refused before hashing.
pub fn matches(token: &str, stored: &[u8]) -> bool {
    is_hex(token, TOKEN_LEN) && bool::from(hash(token).ct_eq(stored))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_fresh_hex_and_only_their_own_hash_matches() {
        let (a, b) = (token().expect("random"), token().expect("random"));
        assert!(is_hex(&a, TOKEN_LEN) && a != b);
        assert!(is_hex(&world_id().expect("random"), WORLD_ID_LEN));
        assert!(matches(&a, &hash(&a)));
        assert!(!matches(&b, &hash(&a)));
        assert!(!matches("", &hash("")));
        assert!(!matches(&a.to_uppercase(), &hash(&a.to_uppercase())));
    }
}
