#include "tbt/dds/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/objects.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>
#include <tinyxml2.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>

namespace tbt::dds {

namespace fs = std::filesystem;

namespace {

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
struct StoreFree {
  void operator()(X509_STORE* s) const { X509_STORE_free(s); }
};
struct StoreCtxFree {
  void operator()(X509_STORE_CTX* c) const { X509_STORE_CTX_free(c); }
};
struct Pkcs7Free {
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
using BioPtr = std::unique_ptr<BIO, BioFree>;
using X509Ptr = std::unique_ptr<X509, X509Free>;
using KeyPtr = std::unique_ptr<EVP_PKEY, KeyFree>;
using StorePtr = std::unique_ptr<X509_STORE, StoreFree>;

// What OpenSSL said, most specific reason last; empty when it said nothing.
std::string openssl_errors() {
  std::string out;
  while (unsigned long e = ERR_get_error()) {
    const char* reason = ERR_reason_error_string(e);
    if (reason == nullptr) continue;
    if (!out.empty()) out += "; ";
    out += reason;
  }
  return out;
}

std::string with_openssl(std::string message) {
  std::string e = openssl_errors();
  return e.empty() ? message : message + " (openssl: " + e + ")";
}

Error file_error(const fs::path& file, const std::string& problem) {
  return Error{ErrorCode::kInvalidArgument, file.string() + ": " + problem};
}

Result<std::string> read_file(const fs::path& file) {
  std::error_code ec;
  auto st = fs::status(file, ec);
  if (ec || !fs::exists(st)) return std::unexpected(file_error(file, "missing"));
  if (!fs::is_regular_file(st)) return std::unexpected(file_error(file, "is not a regular file"));
  if (::access(file.c_str(), R_OK) != 0) {
    return std::unexpected(file_error(file, std::string("not readable: ") + std::strerror(errno)));
  }
  std::ifstream in(file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) return std::unexpected(file_error(file, "cannot be read"));
  return ss.str();
}

BioPtr memory_bio(const std::string& data) {
  return BioPtr(BIO_new_mem_buf(data.data(), static_cast<int>(data.size())));
}

Result<X509Ptr> load_certificate(const fs::path& file) {
  auto data = read_file(file);
  if (!data) return std::unexpected(data.error());
  ERR_clear_error();
  auto bio = memory_bio(*data);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) return std::unexpected(file_error(file, with_openssl("not a PEM certificate")));
  return cert;
}

// Fast DDS's builtin plugins take only these signature algorithms for the CAs.
Result<void> check_signature_algorithm(const fs::path& file, X509* cert) {
  const int nid = X509_get_signature_nid(cert);
  if (nid == NID_ecdsa_with_SHA256 || nid == NID_sha256WithRSAEncryption ||
      nid == NID_sha1WithRSAEncryption) {
    return {};
  }
  return std::unexpected(file_error(
      file, std::string("signed with ") + OBJ_nid2ln(nid) +
                "; Fast DDS's builtin plugins take ecdsa-with-SHA256 or sha256WithRSAEncryption"));
}

Result<X509Ptr> load_ca(const fs::path& file) {
  auto ca = load_certificate(file);
  if (!ca) return ca;
  if (X509_check_ca(ca->get()) == 0) {
    return std::unexpected(
        file_error(file, "is not a CA certificate (no basicConstraints CA:TRUE)"));
  }
  if (auto s = check_signature_algorithm(file, ca->get()); !s) return std::unexpected(s.error());
  return ca;
}

StorePtr store_of(X509* ca) {
  StorePtr store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  return store;
}

std::string subject_rfc2253(X509* cert) {
  BioPtr out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* p = nullptr;
  long n = BIO_get_mem_data(out.get(), &p);
  return std::string(p, static_cast<std::size_t>(n));
}

// The certificate chains to the CA and is valid now, with the flags Fast DDS's PKI-DH uses.
Result<void> verify_chain(const fs::path& cert_file, X509* cert, const fs::path& ca_file,
                          X509* ca) {
  auto store = store_of(ca);
  std::unique_ptr<X509_STORE_CTX, StoreCtxFree> ctx(X509_STORE_CTX_new());
  X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr);
  X509_STORE_CTX_set_flags(ctx.get(), X509_V_FLAG_CHECK_SS_SIGNATURE | X509_V_FLAG_POLICY_CHECK);
  if (X509_verify_cert(ctx.get()) > 0) return {};
  const int err = X509_STORE_CTX_get_error(ctx.get());
  std::string why = X509_verify_cert_error_string(err);
  if (err == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY ||
      err == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT || err == X509_V_ERR_CERT_SIGNATURE_FAILURE) {
    why += " — it was not issued by this keystore's CA";
  }
  ERR_clear_error();
  return std::unexpected(file_error(
      cert_file, "does not verify against the identity CA " + ca_file.string() + ": " + why));
}

Result<KeyPtr> load_private_key(const fs::path& file) {
  auto data = read_file(file);
  if (!data) return std::unexpected(data.error());
  ERR_clear_error();
  auto bio = memory_bio(*data);
  // No password prompt: an encrypted key is an error here (the processes run unattended).
  auto no_password = [](char*, int, int, void*) -> int { return 0; };
  KeyPtr key(PEM_read_bio_PrivateKey(bio.get(), nullptr, no_password, nullptr));
  if (!key) {
    return std::unexpected(
        file_error(file, with_openssl("not a PEM private key (or one protected by a password)")));
  }
  return key;
}

// An S/MIME document signed by the CA, as Fast DDS's Access-Permissions reads it (PKCS7_verify
// with PKCS7_TEXT, the CA as the only trusted certificate). Returns the signed text.
Result<std::string> verify_signed(const fs::path& file, const fs::path& ca_file, X509* ca) {
  auto data = read_file(file);
  if (!data) return std::unexpected(data.error());
  ERR_clear_error();
  auto in = memory_bio(*data);
  BIO* content = nullptr;
  std::unique_ptr<PKCS7, Pkcs7Free> p7(SMIME_read_PKCS7(in.get(), &content));
  BioPtr content_owner(content);
  if (!p7) {
    return std::unexpected(file_error(
        file, with_openssl("not an S/MIME signed document (openssl smime -sign -text)")));
  }
  auto store = store_of(ca);
  BioPtr out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    return std::unexpected(file_error(
        file,
        with_openssl("signature does not verify against the permissions CA " + ca_file.string() +
                     " (signed by another CA, or altered after signing)")));
  }
  char* p = nullptr;
  long n = BIO_get_mem_data(out.get(), &p);
  return std::string(p, static_cast<std::size_t>(n));
}

const tinyxml2::XMLElement* child(const tinyxml2::XMLElement* e, const char* name) {
  return e == nullptr ? nullptr : e->FirstChildElement(name);
}

std::string text_of(const tinyxml2::XMLElement* e) {
  if (e == nullptr || e->GetText() == nullptr) return {};
  std::string s = e->GetText();
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto end = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, end - b + 1);
}

// <domains> of the DDS Security XML: <id>N</id> and <id_range><min/><max/></id_range> entries.
bool domains_cover(const tinyxml2::XMLElement* domains, int domain_id) {
  for (auto* e = child(domains, nullptr); e != nullptr; e = e->NextSiblingElement()) {
    const std::string tag = e->Name();
    if (tag == "id" && text_of(e) == std::to_string(domain_id)) return true;
    if (tag == "id_range") {
      const std::string lo = text_of(child(e, "min")), hi = text_of(child(e, "max"));
      const long min = lo.empty() ? 0 : std::strtol(lo.c_str(), nullptr, 10);
      const long max = hi.empty() ? 1L << 30 : std::strtol(hi.c_str(), nullptr, 10);
      if (domain_id >= min && domain_id <= max) return true;
    }
  }
  return false;
}

Result<void> check_governance(const fs::path& file, const std::string& xml, int domain_id) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    return std::unexpected(
        file_error(file, std::string("signed text is not XML: ") + doc.ErrorStr()));
  }
  auto* rules = child(doc.RootElement(), "domain_access_rules");
  if (rules == nullptr) {
    return std::unexpected(
        file_error(file, "not a governance document (no <domain_access_rules>)"));
  }
  for (auto* r = child(rules, "domain_rule"); r != nullptr;
       r = r->NextSiblingElement("domain_rule")) {
    if (domains_cover(child(r, "domains"), domain_id)) return {};
  }
  return std::unexpected(
      file_error(file, "no <domain_rule> covers domain " + std::to_string(domain_id)));
}

// Squeezes the spaces RFC 2253 allows around ',' and '=' so equal names compare equal.
std::string normalized_name(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == ' ' &&
        ((!out.empty() && (out.back() == ',' || out.back() == '=')) ||
         (i + 1 < s.size() && (s[i + 1] == ',' || s[i + 1] == '=' || s[i + 1] == ' ')))) {
      continue;
    }
    out += c;
  }
  return out;
}

// Fast DDS reads the grant's validity (YYYY-MM-DDTHH:MM:SS) in the process's local time zone.
std::optional<std::time_t> local_time(const std::string& s) {
  std::tm tm{};
  std::istringstream in(s);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return std::nullopt;
  tm.tm_isdst = -1;
  return std::mktime(&tm);
}

Result<void> check_permissions(const fs::path& file, const std::string& xml,
                               const std::string& subject, const fs::path& cert_file,
                               int domain_id) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    return std::unexpected(
        file_error(file, std::string("signed text is not XML: ") + doc.ErrorStr()));
  }
  auto* perms = child(doc.RootElement(), "permissions");
  if (perms == nullptr) {
    return std::unexpected(file_error(file, "not a permissions document (no <permissions>)"));
  }
  std::string subjects;
  for (auto* g = child(perms, "grant"); g != nullptr; g = g->NextSiblingElement("grant")) {
    const std::string name = text_of(child(g, "subject_name"));
    if (normalized_name(name) != normalized_name(subject)) {
      subjects += (subjects.empty() ? "'" : ", '") + name + "'";
      continue;
    }
    auto* validity = child(g, "validity");
    const std::string from = text_of(child(validity, "not_before"));
    const std::string to = text_of(child(validity, "not_after"));
    auto t0 = local_time(from), t1 = local_time(to);
    if (!t0 || !t1) {
      return std::unexpected(file_error(
          file, "grant for '" + subject + "' has no readable <validity> (YYYY-MM-DDTHH:MM:SS)"));
    }
    const std::time_t now = std::time(nullptr);
    if (now < *t0 || now > *t1) {
      return std::unexpected(file_error(file, "grant for '" + subject + "' is valid from " + from +
                                                  " to " + to + " (local time), not now"));
    }
    for (auto* r = child(g, "allow_rule"); r != nullptr; r = r->NextSiblingElement("allow_rule")) {
      if (domains_cover(child(r, "domains"), domain_id)) return {};
    }
    return std::unexpected(file_error(
        file, "grant for '" + subject + "' allows nothing on domain " + std::to_string(domain_id)));
  }
  return std::unexpected(file_error(
      file,
      "no grant for '" + subject + "', the subject of " + cert_file.string() +
          (subjects.empty() ? std::string(" (no grants at all)") : " (grants: " + subjects + ")")));
}

std::string file_uri(const fs::path& p) {
  return "file://" + p.string();
}

}  // namespace

EnclaveFiles enclave_files(const fs::path& keystore, const std::string& enclave) {
  // SROS2 writes enclaves as absolute paths ("/tbt/sim"): KEYSTORE/enclaves/tbt/sim.
  std::string rel = enclave;
  while (!rel.empty() && rel.front() == '/') rel.erase(rel.begin());
  EnclaveFiles f;
  f.directory = keystore / "enclaves" / rel;
  f.identity_ca = f.directory / "identity_ca.cert.pem";
  f.certificate = f.directory / "cert.pem";
  f.private_key = f.directory / "key.pem";
  f.permissions_ca = f.directory / "permissions_ca.cert.pem";
  f.governance = f.directory / "governance.p7s";
  f.permissions = f.directory / "permissions.p7s";
  return f;
}

Result<EnclaveFiles> check_enclave(const SecuritySettings& settings, int domain_id) {
  if (settings.enclave.empty()) return make_error("no enclave name given");
  for (const auto& part : fs::path(settings.enclave)) {
    if (part == "..") return make_error("enclave '" + settings.enclave + "' must not contain '..'");
  }
  std::error_code ec;
  fs::path keystore = fs::absolute(settings.keystore, ec);
  if (ec || !fs::is_directory(keystore)) {
    return make_error(settings.keystore.string() +
                      ": missing: no keystore there (create one with "
                      "deploy/security/make_keystore.sh " +
                      settings.keystore.string() + ")");
  }
  keystore = fs::weakly_canonical(keystore, ec);
  EnclaveFiles f = enclave_files(keystore, settings.enclave);
  if (!fs::is_directory(f.directory)) {
    return make_error(f.directory.string() + ": missing: the keystore has no enclave '" +
                      settings.enclave + "' (deploy/security/make_keystore.sh --enclaves " +
                      settings.enclave + " " + settings.keystore.string() + ")");
  }
  // Every file first, so a missing one is named even when an earlier one is also broken.
  for (const auto* p : {&f.identity_ca, &f.certificate, &f.private_key, &f.permissions_ca,
                        &f.governance, &f.permissions}) {
    if (auto r = read_file(*p); !r) return std::unexpected(r.error());
  }

  auto identity_ca = load_ca(f.identity_ca);
  if (!identity_ca) return std::unexpected(identity_ca.error());
  auto cert = load_certificate(f.certificate);
  if (!cert) return std::unexpected(cert.error());
  if (auto v = verify_chain(f.certificate, cert->get(), f.identity_ca, identity_ca->get()); !v) {
    return std::unexpected(v.error());
  }
  auto key = load_private_key(f.private_key);
  if (!key) return std::unexpected(key.error());
  ERR_clear_error();
  if (X509_check_private_key(cert->get(), key->get()) != 1) {
    ERR_clear_error();
    return std::unexpected(
        file_error(f.private_key, "does not belong to the certificate " + f.certificate.string()));
  }
  f.subject = subject_rfc2253(cert->get());

  auto permissions_ca = load_ca(f.permissions_ca);
  if (!permissions_ca) return std::unexpected(permissions_ca.error());
  auto governance = verify_signed(f.governance, f.permissions_ca, permissions_ca->get());
  if (!governance) return std::unexpected(governance.error());
  if (auto g = check_governance(f.governance, *governance, domain_id); !g) {
    return std::unexpected(g.error());
  }
  auto permissions = verify_signed(f.permissions, f.permissions_ca, permissions_ca->get());
  if (!permissions) return std::unexpected(permissions.error());
  if (auto p = check_permissions(f.permissions, *permissions, f.subject, f.certificate, domain_id);
      !p) {
    return std::unexpected(p.error());
  }
  return f;
}

std::vector<std::pair<std::string, std::string>> security_properties(const EnclaveFiles& f) {
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(f.identity_ca)},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", file_uri(f.certificate)},
      {"dds.sec.auth.builtin.PKI-DH.private_key", file_uri(f.private_key)},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", file_uri(f.permissions_ca)},
      {"dds.sec.access.builtin.Access-Permissions.governance", file_uri(f.governance)},
      {"dds.sec.access.builtin.Access-Permissions.permissions", file_uri(f.permissions)},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

}  // namespace tbt::dds
