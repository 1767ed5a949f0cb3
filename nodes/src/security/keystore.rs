//! A keystore as sros2 lays it out: one CA (identity and permissions) in `public/` and
//! `private/`, the signed governance in `enclaves/`, and per enclave its certificate, key and
//! signed permissions.
//!
//! ```text
//! <keystore>/public/ca.cert.pem            identity_ca.cert.pem, permissions_ca.cert.pem: the same
//! <keystore>/private/ca.key.pem            the CA's key: keep it off the robots
//! <keystore>/enclaves/governance.xml, governance.p7s
//! <keystore>/enclaves/<enclave>/           the six files a participant reads, and permissions.xml
//! ```
//!
//! Keys are ECDSA on P-256, documents signed as S/MIME (multipart/signed, detached, as
//! `openssl smime -sign -text` writes them), as the DDS Security specification asks.

use super::{ENCLAVE_FILES, check_enclave_name, enclave_dir};
use crate::Error;
use openssl::asn1::{Asn1Integer, Asn1Time};
use openssl::bn::{BigNum, MsbOption};
use openssl::ec::{EcGroup, EcKey};
use openssl::hash::MessageDigest;
use openssl::nid::Nid;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::{PKey, Private};
use openssl::stack::Stack;
use openssl::x509::extension::{BasicConstraints, KeyUsage, SubjectKeyIdentifier};
use openssl::x509::{X509, X509Name, X509NameBuilder};
use std::path::{Path, PathBuf};

/// The DDS domains the governance and every grant cover: all that ROS uses.
const DOMAINS: &str = "<domains><id_range><min>0</min><max>232</max></id_range></domains>\n";

/// Years a certificate and a permissions grant hold.
const VALID_YEARS: u32 = 10;

fn ssl(what: &'static str) -> impl FnOnce(openssl::error::ErrorStack) -> Error {
    move |e| Error::Security(format!("{what}: {e}"))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    std::fs::write(path, bytes)
        .map_err(|e| Error::Security(format!("cannot write {}: {e}", path.display())))
}

fn read(path: &Path) -> Result<Vec<u8>, Error> {
    std::fs::read(path).map_err(|e| {
        Error::Security(format!(
            "cannot read {}: {e} (is this a keystore made by `mcaa keystore`?)",
            path.display()
        ))
    })
}

fn mkdir(path: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(path)
        .map_err(|e| Error::Security(format!("cannot create {}: {e}", path.display())))
}

/// A subject of one common name, as UTF8String: the permissions' `subject_name` is parsed to
/// the same encoding, and names compare by encoding too.
fn subject(common_name: &str) -> Result<X509Name, Error> {
    let mut name = X509NameBuilder::new().map_err(ssl("name"))?;
    name.append_entry_by_nid_with_type(
        Nid::COMMONNAME,
        common_name,
        openssl::asn1::Asn1Type::UTF8STRING,
    )
    .map_err(ssl("name"))?;
    Ok(name.build())
}

fn new_key() -> Result<PKey<Private>, Error> {
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1).map_err(ssl("EC group"))?;
    let key = EcKey::generate(&group).map_err(ssl("EC key"))?;
    PKey::from_ec_key(key).map_err(ssl("EC key"))
}

fn serial() -> Result<Asn1Integer, Error> {
    let mut n = BigNum::new().map_err(ssl("serial"))?;
    n.rand(127, MsbOption::MAYBE_ZERO, false)
        .map_err(ssl("serial"))?;
    n.to_asn1_integer().map_err(ssl("serial"))
}

/// A certificate for `common_name`'s key, signed by `issuer` (self-signed when `None`: the CA).
fn certificate(
    common_name: &str,
    key: &PKey<Private>,
    issuer: Option<(&X509, &PKey<Private>)>,
) -> Result<X509, Error> {
    let mut b = X509::builder().map_err(ssl("certificate"))?;
    b.set_version(2).map_err(ssl("certificate"))?;
    let serial = serial()?;
    b.set_serial_number(&serial).map_err(ssl("certificate"))?;
    let name = subject(common_name)?;
    b.set_subject_name(&name).map_err(ssl("certificate"))?;
    match issuer {
        Some((ca, _)) => b.set_issuer_name(ca.subject_name()),
        None => b.set_issuer_name(&name),
    }
    .map_err(ssl("certificate"))?;
    b.set_pubkey(key).map_err(ssl("certificate"))?;
    let not_before = Asn1Time::days_from_now(0).map_err(ssl("validity"))?;
    let not_after = Asn1Time::days_from_now(365 * VALID_YEARS).map_err(ssl("validity"))?;
    b.set_not_before(&not_before).map_err(ssl("certificate"))?;
    b.set_not_after(&not_after).map_err(ssl("certificate"))?;
    let is_ca = issuer.is_none();
    let constraints = if is_ca {
        BasicConstraints::new().critical().ca().pathlen(1).build()
    } else {
        BasicConstraints::new().critical().build()
    }
    .map_err(ssl("certificate"))?;
    b.append_extension(constraints)
        .map_err(ssl("certificate"))?;
    let usage = if is_ca {
        KeyUsage::new()
            .critical()
            .key_cert_sign()
            .crl_sign()
            .digital_signature()
            .build()
    } else {
        KeyUsage::new()
            .critical()
            .digital_signature()
            .key_agreement()
            .build()
    }
    .map_err(ssl("certificate"))?;
    b.append_extension(usage).map_err(ssl("certificate"))?;
    let ski = SubjectKeyIdentifier::new()
        .build(&b.x509v3_context(issuer.map(|(c, _)| c.as_ref()), None))
        .map_err(ssl("certificate"))?;
    b.append_extension(ski).map_err(ssl("certificate"))?;
    let signer = issuer.map(|(_, k)| k).unwrap_or(key);
    b.sign(signer, MessageDigest::sha256())
        .map_err(ssl("certificate"))?;
    Ok(b.build())
}

/// `document` signed by the CA as S/MIME: multipart/signed, the text part then the detached
/// PKCS#7 signature with the signer's certificate.
fn sign(document: &[u8], ca: &X509, ca_key: &PKey<Private>) -> Result<Vec<u8>, Error> {
    let flags = Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT;
    let certs = Stack::new().map_err(ssl("signature"))?;
    let p7 = Pkcs7::sign(ca, ca_key, &certs, document, flags).map_err(ssl("signature"))?;
    p7.to_smime(document, flags).map_err(ssl("signature"))
}

/// The governance every enclave shares: no unauthenticated participant, discovery, liveliness
/// and every topic's data encrypted, reads and writes under access control; on every domain
/// ROS uses (0 to 232).
pub fn governance_xml() -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      {DOMAINS}      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

/// An enclave's permissions: its subject may publish and subscribe every topic on domains 0 to
/// 232 for the certificate's validity; anything else is denied.
pub fn permissions_xml(enclave: &str, not_before: &str, not_after: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{enclave}">
      <subject_name>CN={enclave}</subject_name>
      <validity>
        <not_before>{not_before}</not_before>
        <not_after>{not_after}</not_after>
      </validity>
      <allow_rule>
        {DOMAINS}        <publish>
          <topics>
            <topic>*</topic>
          </topics>
        </publish>
        <subscribe>
          <topics>
            <topic>*</topic>
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"#
    )
}

/// `YYYY-MM-DDThh:mm:ss` (UTC) of a Unix time.
fn xml_date_time(unix: i64) -> String {
    let days = unix.div_euclid(86_400);
    let secs = unix.rem_euclid(86_400);
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

fn ca_paths(keystore: &Path) -> (PathBuf, PathBuf) {
    (
        keystore.join("public").join("ca.cert.pem"),
        keystore.join("private").join("ca.key.pem"),
    )
}

/// Makes a keystore in `keystore` (created if needed): a new CA and the signed governance. An
/// existing keystore is kept as it is (its CA signs new enclaves); returns whether one was
/// made.
pub fn create_keystore(keystore: &Path) -> Result<bool, Error> {
    let (cert_path, key_path) = ca_paths(keystore);
    if cert_path.is_file() && key_path.is_file() {
        return Ok(false);
    }
    for d in ["public", "private", "enclaves"] {
        mkdir(&keystore.join(d))?;
    }
    let key = new_key()?;
    let ca = certificate("sros2CA", &key, None)?;
    let ca_pem = ca.to_pem().map_err(ssl("CA"))?;
    write(&cert_path, &ca_pem)?;
    // One CA serves as both, as sros2 makes it.
    for name in ["identity_ca.cert.pem", "permissions_ca.cert.pem"] {
        write(&keystore.join("public").join(name), &ca_pem)?;
    }
    let key_pem = key.private_key_to_pem_pkcs8().map_err(ssl("CA key"))?;
    write(&key_path, &key_pem)?;
    restrict(&key_path)?;
    let governance = governance_xml();
    let enclaves = keystore.join("enclaves");
    write(&enclaves.join("governance.xml"), governance.as_bytes())?;
    write(
        &enclaves.join("governance.p7s"),
        &sign(governance.as_bytes(), &ca, &key)?,
    )?;
    Ok(true)
}

/// Only the owner reads a private key.
fn restrict(path: &Path) -> Result<(), Error> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))
        .map_err(|e| Error::Security(format!("cannot restrict {}: {e}", path.display())))
}

/// Makes enclave `enclave` (an absolute name: `/fleet`) in the keystore: a key, its
/// certificate from the keystore's CA, its signed permissions, and copies of the CA and the
/// governance, so that the folder alone is what a robot needs. Replaces an enclave of that
/// name. Returns its folder.
pub fn create_enclave(keystore: &Path, enclave: &str) -> Result<PathBuf, Error> {
    check_enclave_name(enclave)?;
    if enclave == "/" {
        return Err(Error::Security(
            "enclave \"/\" is the enclaves folder itself: name one, such as /fleet".into(),
        ));
    }
    let (cert_path, key_path) = ca_paths(keystore);
    let ca = X509::from_pem(&read(&cert_path)?).map_err(ssl("the keystore's CA"))?;
    let ca_key =
        PKey::private_key_from_pem(&read(&key_path)?).map_err(ssl("the keystore's CA key"))?;
    let governance_p7s = read(&keystore.join("enclaves").join("governance.p7s"))?;
    let dir = enclave_dir(keystore, enclave);
    mkdir(&dir)?;
    let key = new_key()?;
    let cert = certificate(enclave, &key, Some((&ca, &ca_key)))?;
    write(
        &dir.join("cert.pem"),
        &cert.to_pem().map_err(ssl("certificate"))?,
    )?;
    let key_file = dir.join("key.pem");
    write(
        &key_file,
        &key.private_key_to_pem_pkcs8().map_err(ssl("key"))?,
    )?;
    restrict(&key_file)?;
    let ca_pem = ca.to_pem().map_err(ssl("CA"))?;
    write(&dir.join("identity_ca.cert.pem"), &ca_pem)?;
    write(&dir.join("permissions_ca.cert.pem"), &ca_pem)?;
    write(&dir.join("governance.p7s"), &governance_p7s)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let permissions = permissions_xml(
        enclave,
        &xml_date_time(now - 60),
        &xml_date_time(now + i64::from(VALID_YEARS) * 365 * 86_400),
    );
    write(&dir.join("permissions.xml"), permissions.as_bytes())?;
    write(
        &dir.join("permissions.p7s"),
        &sign(permissions.as_bytes(), &ca, &ca_key)?,
    )?;
    debug_assert!(ENCLAVE_FILES.iter().all(|f| dir.join(f).is_file()));
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::xml_date_time;

    #[test]
    fn dates_are_utc_civil_times() {
        assert_eq!(xml_date_time(0), "1970-01-01T00:00:00");
        // 2000-03-01 (after a leap day of a century divisible by 400).
        assert_eq!(xml_date_time(951_868_800), "2000-03-01T00:00:00");
        assert_eq!(xml_date_time(1_798_761_599), "2026-12-31T23:59:59");
        assert_eq!(xml_date_time(-1), "1969-12-31T23:59:59");
    }
}
