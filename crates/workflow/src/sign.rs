//! Signed event lines (ed25519): what a signature covers, how it sits in a line, and how
//! it is checked. Pure functions over bytes; the keys' files are `keystore.rs`.
//!
//! A signed line is the unsigned line with one more field at its end:
//! `{…,"kind":"vote",…,"sig":"<128 hex digits>"}`. The signature is over
//! `"regseg event v1\0" || project id || SHA-256(unsigned line)`, where the unsigned line
//! is the line with `,"sig":"…"` cut out (the bytes the writer wrote before signing) and
//! the project id is SHA-256 of `project.json`'s name and creation time: a line signed for
//! one project does not verify in another. Because `prev` (the hash of the previous line,
//! signature included) is inside the signed bytes, a signature also pins the line's place
//! in its log.

use ed25519_dalek::{Signature, Signer, SigningKey, VerifyingKey};
use sha2::{Digest, Sha256};

/// The domain separator in front of every signed message.
const DOMAIN: &[u8] = b"regseg event v1\0";
/// `,"sig":"` + 128 hex digits + `"}`.
const SIG_PREFIX: &[u8] = b",\"sig\":\"";
const SIG_HEX: usize = 128;
const SIG_TAIL: usize = SIG_PREFIX.len() + SIG_HEX + 2;

/// What a project's lines are signed for: SHA-256 of the project's name and creation time.
pub fn project_id(name: &str, created: &str) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(b"regseg project\0");
    h.update(name.as_bytes());
    h.update(b"\0");
    h.update(created.as_bytes());
    h.finalize().into()
}

/// A public key as written in `key` events: 64 lowercase hex digits.
pub fn key_hex(key: &VerifyingKey) -> String {
    hex::encode(key.to_bytes())
}

/// A key's short name for people: its first 16 hex digits.
pub fn fingerprint(key: &[u8; 32]) -> String {
    hex::encode(&key[..8])
}

/// Parses a public key from its hex form; the error says why it is not one.
pub fn parse_key(hex_key: &str) -> Result<[u8; 32], String> {
    let bytes = hex::decode(hex_key).map_err(|e| format!("not hex ({e})"))?;
    let bytes: [u8; 32] = bytes
        .try_into()
        .map_err(|b: Vec<u8>| format!("{} bytes, an ed25519 public key has 32", b.len()))?;
    let key =
        VerifyingKey::from_bytes(&bytes).map_err(|_| "not a point of the curve".to_string())?;
    // A small-order point (the identity and the other seven torsion points) "verifies"
    // signatures made without any secret: never a member's key.
    if key.is_weak() {
        return Err("a weak key (a small-order point of the curve), which proves nothing".into());
    }
    Ok(bytes)
}

/// A line's signature field, as read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SigField {
    /// No `sig` field: an unsigned line (written before signing, or hand-made).
    Unsigned,
    /// A `sig` field that cannot be a signature (not last, not 128 hex digits).
    Malformed(String),
    Signed(Box<[u8; 64]>),
}

/// What the reader keeps of one line for checking its signature later (when the fold
/// knows which key the roster held at that point).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineSig {
    /// SHA-256 of the unsigned line.
    pub digest: [u8; 32],
    pub sig: SigField,
}

impl LineSig {
    pub fn is_signed(&self) -> bool {
        !matches!(self.sig, SigField::Unsigned)
    }
}

/// Splits a line (without its newline) into the digest of its unsigned form and its
/// signature. A trailing CR (a converted line ending) is not part of either.
pub fn split_line(line: &[u8]) -> LineSig {
    hash_and_split(line).1
}

/// The SHA-256 of a line's bytes (CR included) and what [`split_line`] finds in it, in
/// one pass: a signed line has its unsigned part hashed once and the hash finished two
/// ways (with `}` for the signature's digest, with the `sig` field for the line's hash);
/// an unsigned line's digest is its hash.
pub fn hash_and_split(line: &[u8]) -> ([u8; 32], LineSig) {
    let body = line.strip_suffix(b"\r").unwrap_or(line);
    let hash_of = |b: &[u8]| -> [u8; 32] { Sha256::digest(b).into() };
    let (digest, sig, hash) = match sig_tail(body) {
        Some((cut, Some(sig))) => {
            let mut head = Sha256::new();
            head.update(&body[..cut]);
            let mut whole = head.clone();
            whole.update(&line[cut..]);
            head.update(b"}");
            let sig = SigField::Signed(Box::new(sig));
            (head.finalize().into(), sig, whole.finalize().into())
        }
        tail => {
            let hash = hash_of(line);
            let digest = if body.len() == line.len() {
                hash
            } else {
                hash_of(body)
            };
            let sig = match tail {
                Some(_) => {
                    SigField::Malformed("its \"sig\" is not 128 lowercase hex digits".into())
                }
                None if memchr::memmem::find(body, b"\"sig\":\"").is_some() => SigField::Malformed(
                    "its \"sig\" field is not the line's last field, as regseg writes it".into(),
                ),
                None => SigField::Unsigned,
            };
            (digest, sig, hash)
        }
    };
    (hash, LineSig { digest, sig })
}

/// Where a line's trailing `,"sig":"…"}` starts, and its value when that is 128
/// lowercase hex digits; `None` when the line does not end in a `sig` field.
fn sig_tail(line: &[u8]) -> Option<(usize, Option<[u8; 64]>)> {
    if line.len() < SIG_TAIL + 2 || !line.ends_with(b"\"}") {
        return None;
    }
    let cut = line.len() - SIG_TAIL;
    (&line[cut..cut + SIG_PREFIX.len()] == SIG_PREFIX).then(|| {
        (
            cut,
            parse_sig(&line[cut + SIG_PREFIX.len()..line.len() - 2]),
        )
    })
}

/// A `sig` field's value: 128 lowercase hex digits.
fn parse_sig(hex_sig: &[u8]) -> Option<[u8; 64]> {
    let mut sig = [0u8; 64];
    (hex::decode_to_slice(hex_sig, &mut sig).is_ok()
        && hex_sig.iter().all(|c| !c.is_ascii_uppercase()))
    .then_some(sig)
}

fn message(project: &[u8; 32], digest: &[u8; 32]) -> [u8; 80] {
    let mut m = [0u8; 80];
    m[..16].copy_from_slice(DOMAIN);
    m[16..48].copy_from_slice(project);
    m[48..].copy_from_slice(digest);
    m
}

/// Signs an unsigned line (serde_json's bytes of an event, ending in `}`): returns the
/// signed line and what a reader will find in it.
pub fn sign_line(key: &SigningKey, project: &[u8; 32], unsigned: &[u8]) -> (Vec<u8>, LineSig) {
    debug_assert!(unsigned.ends_with(b"}"));
    let digest: [u8; 32] = Sha256::digest(unsigned).into();
    let sig = key.sign(&message(project, &digest)).to_bytes();
    let mut line = Vec::with_capacity(unsigned.len() + SIG_TAIL);
    line.extend_from_slice(&unsigned[..unsigned.len() - 1]);
    line.extend_from_slice(SIG_PREFIX);
    line.extend_from_slice(hex::encode(sig).as_bytes());
    line.extend_from_slice(b"\"}");
    (
        line,
        LineSig {
            digest,
            sig: SigField::Signed(Box::new(sig)),
        },
    )
}

/// Whether `sig` is a valid signature of the line by `key` for `project`.
pub fn verify(project: &[u8; 32], line: &LineSig, key: &[u8; 32]) -> Result<(), String> {
    let sig = match &line.sig {
        SigField::Unsigned => return Err("the line is not signed".into()),
        SigField::Malformed(why) => return Err(why.clone()),
        SigField::Signed(s) => Signature::from_bytes(s),
    };
    let key = VerifyingKey::from_bytes(key).map_err(|_| "the key is not a curve point")?;
    if key.is_weak() {
        return Err("the key is weak (a small-order point), so it proves nothing".into());
    }
    // Strict: no small-order key or signature point, no non-canonical encoding.
    key.verify_strict(&message(project, &line.digest), &sig)
        .map_err(|_| "the signature does not match the line".to_string())
}

/// How the fold asks about a line's signature (the store answers from the lines it read;
/// a fold of bare events, as in tests, has none).
pub trait Signatures {
    /// The signature field of `user`'s line `seq`; `None` for a bare event (no line: its
    /// signature, if it needs one, is taken as already checked).
    fn field(&self, user: &str, seq: u64) -> Option<&SigField>;
    /// Checks the signature of `user`'s line `seq` against `key`.
    fn verify(&mut self, user: &str, seq: u64, key: &[u8; 32]) -> Result<(), String>;
}

/// Bare events (e.g. `Workflow::events()` folded again): no lines, signatures taken as
/// already checked.
pub struct Bare;

impl Signatures for Bare {
    fn field(&self, _: &str, _: u64) -> Option<&SigField> {
        None
    }
    fn verify(&mut self, _: &str, _: u64, _: &[u8; 32]) -> Result<(), String> {
        Err("the line is not signed".into())
    }
}

/// The seed of a new key from the operating system's generator.
pub fn generate() -> Result<SigningKey, String> {
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).map_err(|e| format!("the system's random generator: {e}"))?;
    Ok(SigningKey::from_bytes(&seed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(n: u8) -> SigningKey {
        SigningKey::from_bytes(&[n; 32])
    }

    #[test]
    fn hashing_and_splitting_in_one_pass_gives_the_line_hash_and_the_signed_digest() {
        let unsigned = br#"{"v":1,"user":"ann","seq":1}"#;
        let (signed, written) = sign_line(&key(1), &[7; 32], unsigned);
        let mut upper = signed.clone();
        let n = upper.len();
        upper[n - 5] = b'A';
        let mut cr = signed.clone();
        cr.push(b'\r');
        let hash = |b: &[u8]| -> [u8; 32] { Sha256::digest(b).into() };
        let unsigned_sig = LineSig {
            digest: hash(unsigned),
            sig: SigField::Unsigned,
        };
        let cases: [(&[u8], LineSig); 5] = [
            (&signed, written.clone()),
            (&cr, written.clone()),
            (unsigned, unsigned_sig),
            (
                br#"{"sig":"00","v":1}"#,
                LineSig {
                    digest: hash(br#"{"sig":"00","v":1}"#),
                    sig: SigField::Malformed(
                        "its \"sig\" field is not the line's last field, as regseg writes it"
                            .into(),
                    ),
                },
            ),
            (
                &upper,
                LineSig {
                    digest: hash(&upper),
                    sig: SigField::Malformed("its \"sig\" is not 128 lowercase hex digits".into()),
                },
            ),
        ];
        for (line, want) in cases {
            let (h, sig) = hash_and_split(line);
            assert_eq!(h, hash(line), "{}", String::from_utf8_lossy(line));
            assert_eq!(sig, want, "{}", String::from_utf8_lossy(line));
            assert_eq!(split_line(line), want);
        }
        let (_, sig) = hash_and_split(&signed);
        assert!(verify(&[7; 32], &sig, &key(1).verifying_key().to_bytes()).is_ok());
    }

    #[test]
    fn a_signed_line_verifies_and_any_change_does_not() {
        let project = project_id("p", "2026-12-18T00:00:00Z");
        let unsigned = br#"{"v":1,"user":"ann","seq":1,"kind":"comment","text":"x"}"#;
        let (line, sig) = sign_line(&key(1), &project, unsigned);
        assert!(line.ends_with(b"\"}") && line.len() == unsigned.len() + SIG_TAIL - 1);
        let read = split_line(&line);
        assert_eq!(read, sig);
        let ann = key(1).verifying_key().to_bytes();
        let bob = key(2).verifying_key().to_bytes();
        verify(&project, &read, &ann).unwrap();
        // Another key, another project, a changed byte, a CR LF line ending.
        assert!(verify(&project, &read, &bob).is_err());
        assert!(verify(&project_id("q", "2026-12-18T00:00:00Z"), &read, &ann).is_err());
        let mut edited = line.clone();
        edited[30] ^= 1;
        assert!(verify(&project, &split_line(&edited), &ann).is_err());
        let mut crlf = line.clone();
        crlf.push(b'\r');
        verify(&project, &split_line(&crlf), &ann).unwrap();
        // The unsigned form is exactly what was signed.
        let json: serde_json::Value = serde_json::from_slice(&line).unwrap();
        assert_eq!(json["text"], "x");
    }

    #[test]
    fn unsigned_and_malformed_signatures_are_told_apart() {
        assert_eq!(split_line(br#"{"a":1}"#).sig, SigField::Unsigned);
        let moved = format!(r#"{{"sig":"{}","a":1}}"#, "0".repeat(128));
        assert!(matches!(
            split_line(moved.as_bytes()).sig,
            SigField::Malformed(_)
        ));
        let short = r#"{"a":1,"sig":"abcd"}"#;
        assert!(matches!(
            split_line(short.as_bytes()).sig,
            SigField::Malformed(_)
        ));
        let upper = format!(r#"{{"a":1,"sig":"{}"}}"#, "A".repeat(128));
        assert!(matches!(
            split_line(upper.as_bytes()).sig,
            SigField::Malformed(_)
        ));
        for junk in [&b""[..], b"}", b"\"}", &[0xff; 200]] {
            let _ = split_line(junk);
        }
    }

    #[test]
    fn a_signature_with_a_non_canonical_scalar_is_refused() {
        // The group order L, little-endian: S + L is the same scalar, another encoding.
        const L: [u8; 32] = [
            0xed, 0xd3, 0xf5, 0x5c, 0x1a, 0x63, 0x12, 0x58, 0xd6, 0x9c, 0xf7, 0xa2, 0xde, 0xf9,
            0xde, 0x14, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x10,
        ];
        let project = [9; 32];
        let (_, sig) = sign_line(&key(4), &project, br#"{"v":1}"#);
        let public = key(4).verifying_key().to_bytes();
        verify(&project, &sig, &public).unwrap();
        let SigField::Signed(bytes) = &sig.sig else {
            panic!("signed")
        };
        let mut wide = **bytes;
        let mut carry = 0u16;
        for (b, l) in wide[32..].iter_mut().zip(L) {
            let t = u16::from(*b) + u16::from(l) + carry;
            *b = t as u8;
            carry = t >> 8;
        }
        let other = LineSig {
            digest: sig.digest,
            sig: SigField::Signed(Box::new(wide)),
        };
        assert!(verify(&project, &other, &public).is_err());
    }

    #[test]
    fn keys_parse_from_hex_and_bad_ones_are_named() {
        let k = key(3).verifying_key();
        assert_eq!(parse_key(&key_hex(&k)).unwrap(), k.to_bytes());
        assert!(parse_key("zz").unwrap_err().contains("not hex"));
        assert!(parse_key("abcd").unwrap_err().contains("2 bytes"));
        let identity = format!("01{}", "0".repeat(62));
        assert!(parse_key(&identity).unwrap_err().contains("weak"));
        assert_eq!(fingerprint(&k.to_bytes()).len(), 16);
    }
}
