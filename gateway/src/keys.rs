//! The gateways' keys: a small certificate authority of one loop and a certificate and key for
//! each side, for Zenoh's mutual TLS. Each side's directory holds what goes to that host and
//! nothing else; the CA's own key is not kept, so no one can make a third certificate it trusts.

use crate::Side;
use rcgen::{BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose};
use std::io::Write;
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// The CA certificate's file in a side's directory.
pub const CA_FILE: &str = "ca.pem";
/// The side's certificate's file.
pub const CERT_FILE: &str = "cert.pem";
/// The side's private key's file.
pub const KEY_FILE: &str = "key.pem";

/// How long the certificates are valid from the day they are made [days].
const VALID_DAYS: i64 = 2 * 365;

/// The common name of a side's certificate: what the other side's access control knows it by.
pub fn common_name(side: Side) -> &'static str {
    match side {
        Side::Plant => "attitude-rt plant",
        Side::Controller => "attitude-rt controller",
    }
}

/// The directory of a side's keys under `out`.
pub fn side_dir(out: &Path, side: Side) -> PathBuf {
    out.join(match side {
        Side::Plant => "plant",
        Side::Controller => "controller",
    })
}

/// Writes a new CA and each side's certificate and key under `out` (`out/plant`, `out/controller`,
/// directories 0700, files 0600); refuses a directory that already holds keys.
pub fn write_keys(out: &Path) -> Result<(), String> {
    let failed = |what: &str, e: rcgen::Error| format!("cannot make the {what}: {e}");
    let now = time::OffsetDateTime::now_utc();
    let (not_before, not_after) = (now - time::Duration::days(1), now + time::Duration::days(VALID_DAYS));
    let mut ca = CertificateParams::new(Vec::new()).map_err(|e| failed("CA", e))?;
    ca.distinguished_name.push(DnType::CommonName, "attitude-rt loop CA");
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    (ca.not_before, ca.not_after) = (not_before, not_after);
    let ca_key = KeyPair::generate().map_err(|e| failed("CA key", e))?;
    let ca_pem = ca.self_signed(&ca_key).map_err(|e| failed("CA", e))?.pem();
    let issuer = Issuer::new(ca, ca_key);
    for side in [Side::Plant, Side::Controller] {
        let name = common_name(side);
        let mut params = CertificateParams::new(vec![name.replace(' ', "-")]).map_err(|e| failed(name, e))?;
        params.distinguished_name.push(DnType::CommonName, name);
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        // A gateway listens or connects, whichever its host's network allows.
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        params.use_authority_key_identifier_extension = true;
        (params.not_before, params.not_after) = (not_before, not_after);
        let key = KeyPair::generate().map_err(|e| failed(name, e))?;
        let cert = params.signed_by(&key, &issuer).map_err(|e| failed(name, e))?;
        let dir = side_dir(out, side);
        std::fs::DirBuilder::new().recursive(true).mode(0o700).create(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for (file, text) in [(CA_FILE, &ca_pem), (CERT_FILE, &cert.pem()), (KEY_FILE, &key.serialize_pem())] {
            write_private(&dir.join(file), text)?;
        }
    }
    Ok(())
}

/// Creates `path` readable by its owner only and writes `text`; an existing file is refused.
fn write_private(path: &Path, text: &str) -> Result<(), String> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(|e| format!("{}: {e} (keys are never overwritten: choose a new --out)", path.display()))?;
    file.write_all(text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn each_side_gets_the_ca_and_its_own_key_readable_by_the_owner_only_and_nothing_is_overwritten() {
        let out = std::env::temp_dir().join(format!("attitude-gateway-keys-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        write_keys(&out).unwrap();
        let ca = std::fs::read_to_string(side_dir(&out, Side::Plant).join(CA_FILE)).unwrap();
        for side in [Side::Plant, Side::Controller] {
            let dir = side_dir(&out, side);
            assert_eq!(std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777, 0o700);
            for file in [CA_FILE, CERT_FILE, KEY_FILE] {
                assert_eq!(std::fs::metadata(dir.join(file)).unwrap().permissions().mode() & 0o777, 0o600, "{side:?} {file}");
            }
            assert_eq!(std::fs::read_to_string(dir.join(CA_FILE)).unwrap(), ca, "one CA for both sides");
            assert!(std::fs::read_to_string(dir.join(KEY_FILE)).unwrap().starts_with("-----BEGIN PRIVATE KEY-----"));
        }
        let key = |side| std::fs::read_to_string(side_dir(&out, side).join(KEY_FILE)).unwrap();
        assert_ne!(key(Side::Plant), key(Side::Controller));
        assert!(write_keys(&out).unwrap_err().contains("never overwritten"));
        std::fs::remove_dir_all(&out).unwrap();
    }
}
