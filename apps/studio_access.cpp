#include "studio_access.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <random>

#include "tpgmm/error.hpp"

namespace tpgmm::studio {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

bool name_chars(const std::string& s) {
  return !s.empty() && s.size() <= 253 && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '-';
  });
}

bool ipv6_chars(const std::string& s) {
  return !s.empty() && s.size() <= 45 && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isxdigit(c) || c == ':' || c == '.';
  });
}

bool ipv4_literal(const std::string& s) {
  int parts = 0;
  std::size_t i = 0;
  while (i <= s.size()) {
    std::size_t j = i;
    while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
    if (j == i || j - i > 3 || std::stoi(s.substr(i, j - i)) > 255) return false;
    ++parts;
    if (j == s.size()) break;
    if (s[j] != '.') return false;
    i = j + 1;
  }
  return parts == 4;
}

// "name", "name:port", "[v6]" or "[v6]:port" (lower-cased) into host (IPv6 kept in brackets) and
// port (`default_port` when none is written); false when it is none of these.
bool split_authority(const std::string& a, int default_port, std::string& host, int& port) {
  std::string rest;
  if (!a.empty() && a[0] == '[') {
    const auto close = a.find(']');
    if (close == std::string::npos || !ipv6_chars(a.substr(1, close - 1))) return false;
    host = a.substr(0, close + 1);
    rest = a.substr(close + 1);
  } else {
    const auto colon = a.find(':');
    host = a.substr(0, colon);
    rest = colon == std::string::npos ? "" : a.substr(colon);
    if (!name_chars(host)) return false;
  }
  if (rest.empty()) {
    port = default_port;
    return true;
  }
  if (rest[0] != ':' || rest.size() < 2 || rest.size() > 6) return false;
  port = 0;
  for (std::size_t i = 1; i < rest.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(rest[i]))) return false;
    port = port * 10 + (rest[i] - '0');
  }
  return port > 0 && port <= 65535;
}

std::string bracketed(const std::string& host) {
  return host.find(':') != std::string::npos ? "[" + host + "]" : host;
}

}  // namespace

bool Access::is_loopback(const std::string& host) {
  const std::string h = lower(host);
  return h == "localhost" || h == "::1" || h == "[::1]" ||
         (h.rfind("127.", 0) == 0 && ipv4_literal(h));
}

std::string Access::random_token() {
  std::random_device source;  // the kernel's random source (getrandom / /dev/urandom)
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 4; ++i) {
    const std::uint32_t w = source();
    for (int b = 0; b < 8; ++b) t += hex[(w >> (4 * b)) & 0xF];
  }
  return t;
}

Access::Access(const std::string& listen_host, const std::vector<std::string>& allow_hosts,
               std::string token)
    : listen_host_(lower(listen_host)), token_(std::move(token)) {
  any_address_ = listen_host_ == "0.0.0.0" || listen_host_ == "::" || listen_host_ == "[::]";
  for (const auto& n : allow_hosts) {
    const std::string name = lower(n);
    const std::string bare = !name.empty() && name[0] == '.' ? name.substr(1) : name;
    if (!name_chars(bare) || bare.find_first_not_of('.') == std::string::npos) {
      throw InvalidInput("--allow-host \"" + n +
                         "\": a host name (letters, digits, '.', '-'; a leading '.' also "
                         "allows its subdomains) without port or scheme");
    }
    names_.push_back(name);
  }
  if (!token_.empty()) {
    const bool ok = token_.size() >= 16 && token_.size() <= 256 &&
                    std::all_of(token_.begin(), token_.end(), [](unsigned char c) {
                      return std::isalnum(c) || c == '-' || c == '_';
                    });
    if (!ok) {
      throw InvalidInput(
          "--token: 16 to 256 characters of letters, digits, '-' and '_' (it travels in a URL)");
    }
  }
}

void Access::bind_port(int port) {
  port_ = port;
  // Appended, not `a + b` of temporaries: GCC 12 -O3 reports a false -Wrestrict overlap there.
  std::string suffix = ":";
  suffix += std::to_string(port);
  exact_ = {bracketed(listen_host_) + suffix};
  if (is_loopback(listen_host_)) {
    for (const char* name : {"localhost", "127.0.0.1", "[::1]"}) exact_.insert(name + suffix);
  }
}

bool Access::host_allowed(const std::string& host_header) const {
  std::string host;
  int port = 0;
  if (!split_authority(lower(trim(host_header)), 80, host, port)) return false;
  if (exact_.count(host + ":" + std::to_string(port)) != 0) return true;
  if (any_address_ && port_ != 0 && port == port_) {
    const bool v6 = host.size() > 2 && host[0] == '[';
    if (v6 || ipv4_literal(host)) return true;  // an IP literal cannot be rebound
  }
  for (const auto& name : names_) {
    if (name[0] == '.') {
      if (host == name.substr(1) ||
          (host.size() > name.size() &&
           host.compare(host.size() - name.size(), name.size(), name) == 0)) {
        return true;
      }
    } else if (host == name) {
      return true;
    }
  }
  return false;
}

bool Access::origin_allowed(const std::string& origin) const {
  const std::string o = lower(trim(origin));
  int default_port = 0;
  std::string rest;
  if (o.rfind("http://", 0) == 0) {
    default_port = 80;
    rest = o.substr(7);
  } else if (o.rfind("https://", 0) == 0) {
    default_port = 443;  // behind a TLS proxy named by --allow-host
    rest = o.substr(8);
  } else {
    return false;  // "null" (sandboxed frames, file: pages) and other schemes
  }
  const std::string authority = rest.substr(0, rest.find_first_of("/?#"));
  std::string host;
  int port = 0;
  if (!split_authority(authority, default_port, host, port)) return false;
  return host_allowed(host + ":" + std::to_string(port));
}

bool Access::token_matches(const std::string& candidate) const {
  // Constant time in the candidate's content: a timing difference must not tell how many leading
  // characters were right.
  if (candidate.size() != token_.size()) return false;
  unsigned diff = 0;
  for (std::size_t i = 0; i < token_.size(); ++i) {
    diff |= static_cast<unsigned char>(candidate[i]) ^ static_cast<unsigned char>(token_[i]);
  }
  return diff == 0;
}

std::string Access::set_cookie() const {
  return std::string(cookie_name) + "=" + token_ + "; Path=/; HttpOnly; SameSite=Strict";
}

std::optional<Access::Refusal> Access::check(
    const std::string& method, const std::string& path,
    const std::function<std::string(const std::string&)>& header,
    const std::string& query_token) const {
  const std::string host = header("Host");
  if (host.empty()) return Refusal{403, "refused: the request has no Host header"};
  if (!host_allowed(host)) {
    return Refusal{403, std::string("refused: Host header \"") + host.substr(0, 200) +
                            "\" is not this studio's address (tpgmm studio --allow-host NAME "
                            "answers another name)"};
  }
  if (needs_token()) {
    bool ok = !query_token.empty() && token_matches(query_token);
    const std::string auth = trim(header("Authorization"));
    if (!ok && auth.size() > 7 && lower(auth.substr(0, 7)) == "bearer ") {
      ok = token_matches(trim(auth.substr(7)));
    }
    if (!ok) {
      const std::string cookies = header("Cookie");
      std::size_t i = 0;
      while (!ok && i < cookies.size()) {
        const auto end = std::min(cookies.find(';', i), cookies.size());
        const std::string c = trim(cookies.substr(i, end - i));
        const std::string prefix = std::string(cookie_name) + "=";
        if (c.rfind(prefix, 0) == 0) ok = token_matches(c.substr(prefix.size()));
        i = end + 1;
      }
    }
    if (!ok) {
      return Refusal{401,
                     "refused: this studio needs its token (open the URL it printed, "
                     "http://HOST:PORT/?token=..., or send Authorization: Bearer TOKEN)"};
    }
  }
  const bool changes_state =
      method == "POST" || method == "PUT" || method == "DELETE" || method == "PATCH";
  if (changes_state) {
    // The Origin, or without one the Referer (older browsers, some same-origin form posts).
    std::string which = "Origin", source = header("Origin");
    if (source.empty()) which = "Referer", source = header("Referer");
    if (!source.empty() && !origin_allowed(source)) {
      return Refusal{403, "refused: " + which + " \"" + source.substr(0, 200) +
                              "\" is not this studio's (cross-site request)"};
    }
    if (path.rfind("/api/", 0) == 0) {
      const std::string type = header("Content-Type");
      const std::string media = lower(trim(type.substr(0, type.find(';'))));
      if (media != "application/json") {
        return Refusal{415, "refused: an API body must be Content-Type application/json, got " +
                                (type.empty() ? std::string("none")
                                              : std::string("\"") + type.substr(0, 100) + "\"")};
      }
    }
  }
  return std::nullopt;
}

}  // namespace tpgmm::studio
