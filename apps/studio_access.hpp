// Who may talk to the studio (docs/STUDIO.md, "Who can reach the studio"): the checks a request
// passes before any route sees it, as plain functions of the request's method, path and headers so
// that they are tested without a socket. They close the holes a local web server has:
//   - DNS rebinding: a page on evil.example rebinds its name to 127.0.0.1 and is then same-origin
//     with the studio; its requests carry `Host: evil.example:PORT`, so only the studio's own
//     address (and, on loopback, localhost/127.0.0.1/[::1]) and --allow-host names are answered;
//   - cross-site requests: a foreign page may send a "simple" POST (text/plain, no preflight);
//     a state-changing request with a foreign Origin (or Referer) is refused, and API bodies must
//     be application/json, which a foreign page cannot send without a CORS preflight the studio
//     never grants;
//   - off loopback, anyone on the network: a token (printed in the first line's URL, then an
//     HttpOnly SameSite=Strict cookie) is needed for every request.
#pragma once

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace tpgmm::studio {

/// What the server was started with, reduced to what the checks need.
class Access {
 public:
  /// `listen_host` as given to --host (an IPv6 address without brackets), the --allow-host names
  /// (a name matches that host name at any port; ".example.org" matches example.org and its
  /// subdomains), and the token (empty: none needed). Throws InvalidInput on an --allow-host that
  /// is not a host name or on a token that is not 16..256 URL-safe characters, so that a bad
  /// option is refused before the port is bound.
  Access(const std::string& listen_host, const std::vector<std::string>& allow_hosts,
         std::string token);
  /// The port bound (known only after binding); before it, every Host is refused.
  void bind_port(int port);

  /// The refusal of a request, if it is refused: status (401, 403 or 415) and one line.
  struct Refusal {
    int status;
    std::string message;
  };
  /// `header(name)` returns a request header's value ("" when absent; names case-insensitive).
  /// `query_token` is the request's `token=` query parameter ("" when absent).
  std::optional<Refusal> check(const std::string& method, const std::string& path,
                               const std::function<std::string(const std::string&)>& header,
                               const std::string& query_token) const;

  /// Whether a token is needed, and the cookie that carries it once the page was opened with it.
  bool needs_token() const { return !token_.empty(); }
  /// `candidate` is the token, compared in constant time.
  bool token_matches(const std::string& candidate) const;
  static constexpr const char* cookie_name = "tpgmm_studio_token";
  std::string set_cookie() const;

  /// True for the loopback names and addresses (127.0.0.0/8, ::1, localhost).
  static bool is_loopback(const std::string& host);
  /// A token of 32 hex digits from the operating system's random source.
  static std::string random_token();

 private:
  bool host_allowed(const std::string& host_header) const;
  bool origin_allowed(const std::string& origin) const;

  std::string listen_host_;  ///< lower case
  int port_ = 0;
  bool any_address_;                ///< listening on 0.0.0.0 / ::: any IP literal is the studio's
  std::set<std::string> exact_;     ///< "host:port", lower case (IPv6 in brackets)
  std::vector<std::string> names_;  ///< --allow-host, lower case
  std::string token_;
};

}  // namespace tpgmm::studio
