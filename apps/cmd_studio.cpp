// `tpgmm studio`: the teaching studio's HTTP server (docs/STUDIO.md). The page (studio/, compiled
// into the tool at build time, apps/studio_page.hpp; or, with --static DIR, the files of DIR) and
// the JSON API of apps/studio_api.cpp, served by cpp-httplib; plus, with --dir, files in one
// directory. Stops cleanly on SIGINT and SIGTERM.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "studio_access.hpp"
#include "studio_api.hpp"
#include "studio_page.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

// Last, after Eigen: httplib.h includes <resolv.h>, whose `_res` macro would rewrite a parameter
// name in Eigen's product kernels.
#include <httplib.h>
#undef _res

namespace tpgmm::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct StudioArgs {
  std::string host = "127.0.0.1", dir, static_dir, token;
  std::vector<std::string> allow_hosts;
  int port = 8080;
};

// Worker threads answering connections. Bounded, and more than the cores: a connection holds its
// worker while its request arrives, so a few slow clients (a byte a second keeps every read
// within the read timeout) must not take every worker; see docs/RELIABILITY.md, "Under load".
constexpr std::size_t worker_threads = 32;

// API answers go uncompressed: Debian's httplib compresses the exact types it lists (among them
// "application/json") with Brotli at quality 11 when the client accepts it, which cost 50-80 ms
// per 32 kB reproduction on loopback -- most of a live drag's round trip (docs/STUDIO.md, "Live
// dragging"). The charset parameter is correct for JSON and is not on that list;
// test_studio_api checks that no answer carries a Content-Encoding.
void send(httplib::Response& res, const studio::Answer& a) {
  res.status = a.status;
  res.set_content(a.body, "application/json; charset=utf-8");
}

// The socket of the connection a request arrived on, found by its peer's address and port (httplib
// 0.11 does not hand it to handlers), or -1. Used only to notice that the client went away.
int connection_socket(const std::string& peer_addr, int peer_port) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc/self/fd", ec)) {
    int fd = -1;
    try {
      fd = std::stoi(e.path().filename().string());
    } catch (const std::exception&) {
      continue;
    }
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    if (getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) continue;
    char text[INET6_ADDRSTRLEN] = {};
    int port = -1;
    if (addr.ss_family == AF_INET) {
      const auto* a4 = reinterpret_cast<const sockaddr_in*>(&addr);
      inet_ntop(AF_INET, &a4->sin_addr, text, sizeof text);
      port = ntohs(a4->sin_port);
    } else if (addr.ss_family == AF_INET6) {
      const auto* a6 = reinterpret_cast<const sockaddr_in6*>(&addr);
      inet_ntop(AF_INET6, &a6->sin6_addr, text, sizeof text);
      port = ntohs(a6->sin6_port);
    }
    if (port == peer_port && peer_addr == text) return fd;
  }
  return -1;
}

// True once the peer has closed its side (or the connection broke): nothing will read the answer.
bool peer_gone(int fd) {
  if (fd < 0) return false;
  pollfd p{fd, POLLRDHUP, 0};
  return poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

// Plain names only: no separators, no "..", no hidden files; served only when the path is a
// regular file and not a symbolic link (so nothing outside the folder is reachable).
bool plain_name(const std::string& name) {
  static const std::regex re("[A-Za-z0-9_][A-Za-z0-9._-]{0,127}");
  return std::regex_match(name, re) && name.find("..") == std::string::npos;
}

bool regular_file_here(const fs::path& p) {
  std::error_code ec;
  const auto st = fs::symlink_status(p, ec);
  return !ec && fs::is_regular_file(st);
}

const char* content_type(const std::string& name) {
  const auto ext = fs::path(name).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  return "application/octet-stream";
}

// The page's file `name`: from --static DIR when given (a plain file directly in DIR, not a
// symbolic link), else the copy compiled into the tool. Nothing for a name that is not plain.
std::optional<std::string> page_file(const fs::path& static_dir, const std::string& name) {
  if (!plain_name(name)) return std::nullopt;
  if (!static_dir.empty()) {
    const fs::path p = static_dir / name;
    if (!regular_file_here(p)) return std::nullopt;
    return read_text_file(p.string());
  }
  for (const auto& f : studio::page_files()) {
    if (name == f.name) return std::string(reinterpret_cast<const char*>(f.data), f.size);
  }
  return std::nullopt;
}

void serve_static(const fs::path& static_dir, const std::string& name, httplib::Response& res) {
  const auto body = page_file(static_dir, name);
  if (!body) {
    send(res, studio::error_answer(404, "no file /" + name + " in the studio"));
    return;
  }
  res.set_content(*body, content_type(name));
  res.set_header("Cache-Control", "no-cache");
}

// --static DIR: a folder that holds the page (index.html at least), checked before the port is
// bound; its canonical path.
fs::path static_folder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InvalidInput("--static " + dir + " is not a directory");
  const fs::path root = fs::canonical(dir);
  if (!regular_file_here(root / "index.html")) {
    throw InvalidInput("--static " + dir +
                       " holds no index.html (a plain file, not a symbolic link): give the folder "
                       "of the page, e.g. studio/ of the source tree");
  }
  return root;
}

// The --dir routes: plain *.json names inside DIR, written atomically, never replaced unless
// the request says overwrite=1.
bool json_file_name(const std::string& name) {
  return plain_name(name) && name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
}

studio::Answer bad_name(const std::string& name) {
  return studio::error_answer(400,
                              "file names are plain names ending in .json (letters, digits, "
                              "'.', '_', '-'), got \"" +
                                  name + "\"");
}

studio::Answer list_files(const fs::path& dir) {
  json files = json::array();
  std::vector<fs::path> paths;
  for (const auto& e : fs::directory_iterator(dir)) {
    const auto name = e.path().filename().string();
    if (json_file_name(name) && regular_file_here(e.path())) paths.push_back(e.path());
  }
  std::sort(paths.begin(), paths.end());
  for (const auto& p : paths) {
    std::string format;
    try {
      const auto j = json::parse(read_text_file(p.string()));
      if (j.is_object() && j.contains("format") && j["format"].is_string()) format = j["format"];
    } catch (const std::exception&) {
      format = "";  // not JSON: listed, its format unknown
    }
    files.push_back({{"name", p.filename().string()},
                     {"bytes", fs::file_size(p)},
                     {"format", format.empty() ? json(nullptr) : json(format)}});
  }
  return {200, json{{"files", files}}.dump()};
}

studio::Answer get_file(const fs::path& dir, const std::string& name) {
  if (!json_file_name(name)) {
    return bad_name(name);
  }
  const fs::path p = dir / name;
  if (!regular_file_here(p)) return studio::error_answer(404, "no file " + name + " in --dir");
  return {200, read_text_file(p.string())};
}

studio::Answer put_file(const fs::path& dir, const std::string& name, const std::string& body,
                        bool overwrite) {
  if (!json_file_name(name)) {
    return bad_name(name);
  }
  // Only what the tool reads is written: the body is read by the library's own reader.
  json j;
  try {
    j = json::parse(body);
  } catch (const json::exception& e) {
    return studio::error_answer(400, name + ": malformed JSON: " + e.what());
  }
  const std::string format = j.is_object() ? j.value("format", "") : "";
  if (format == "tpgmm.skill") {
    (void)parse_skill(body, name);
  } else if (format == "tpgmm.demonstrations") {
    (void)parse_demonstrations(body, name);
  } else {
    return studio::error_answer(
        400, name + ": only tpgmm.skill and tpgmm.demonstrations files are saved, got format " +
                 (format.empty() ? std::string("none") : "\"" + format + "\""));
  }
  const fs::path p = dir / name;
  std::error_code ec;
  if (fs::exists(fs::symlink_status(p, ec))) {
    if (!regular_file_here(p)) return studio::error_answer(400, name + " is not a plain file");
    if (!overwrite) {
      return studio::error_answer(409, name + " exists; PUT with ?overwrite=1 replaces it");
    }
  }
  write_file_atomic(p.string(), body);
  return {201, json{{"saved", name}}.dump()};
}

int run_studio(const StudioArgs& a) {
  const fs::path root = a.static_dir.empty() ? fs::path() : static_folder(a.static_dir);
  fs::path dir;
  if (!a.dir.empty()) {
    std::error_code ec;
    if (!fs::is_directory(a.dir, ec)) throw InvalidInput("--dir " + a.dir + " is not a directory");
    dir = fs::canonical(a.dir);
  }
  // The token: --token, else $TPGMM_STUDIO_TOKEN, else off loopback a random one; loopback
  // without either needs none (its Host and Origin checks are what keep other pages out).
  std::string token = a.token;
  if (token.empty()) {
    const char* env = std::getenv("TPGMM_STUDIO_TOKEN");
    if (env != nullptr) token = env;
  }
  if (token.empty() && !studio::Access::is_loopback(a.host)) token = studio::Access::random_token();
  // Checked now, before the port is bound; the port is given once bound (bind_port below).
  studio::Access access(a.host, a.allow_hosts, token);

  studio::Limits limits;
  studio::Api api(limits, !dir.empty());
  httplib::Server server;
  server.new_task_queue = [] { return new httplib::ThreadPool(worker_threads); };
  server.set_payload_max_length(limits.body_bytes);
  // Every request passes Host, token, Origin and content-type checks before any route (and before
  // its body is read); a refusal closes the connection so that an unread body is not taken for
  // the next request.
  server.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    const std::string query_token = req.has_param("token") ? req.get_param_value("token") : "";
    const auto refusal = access.check(
        req.method, req.path,
        [&req](const std::string& name) { return req.get_header_value(name); }, query_token);
    if (refusal) {
      send(res, studio::error_answer(refusal->status, refusal->message));
      // (httplib adds the header itself when the request asked to close)
      if (req.get_header_value("Connection") != "close") res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (access.needs_token() && access.token_matches(query_token)) {
      res.set_header("Set-Cookie", access.set_cookie());
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second studio on a
  // busy port would bind too and share its connections instead of failing.
  // TCP_NODELAY (accepted sockets inherit it): httplib writes an answer's headers and body
  // separately, and on a kept-alive connection Nagle + the browser's delayed ACK held every answer
  // ~40 ms (a live drag at 20 frames a second). A 1 s keep-alive: an idle browser connection
  // held a SIGTERM stop for httplib's default 5 s.
  // The listening socket is the last one httplib creates (it tries each address in turn).
  std::atomic<socket_t> listening{INVALID_SOCKET};
  server.set_socket_options([&listening](socket_t sock) {
    listening = sock;
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  });
  server.set_keep_alive_timeout(1);
  // A drag sends a request every animation frame on one connection; httplib's default closes a
  // connection after 5 requests, so every fifth move paid a new connection (connect, accept, a
  // worker taken) on top of its round trip. A connection is still closed after 1 s idle.
  server.set_keep_alive_max_count(100000);
  server.set_error_handler(httplib::Server::HandlerWithResponse([&](const httplib::Request& req,
                                                                    httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    std::string message = "error " + std::to_string(res.status);
    if (res.status == 404) message = "no route " + req.method + " " + req.path;
    if (res.status == 413) {
      message = "request body over the limit of " + std::to_string(limits.body_bytes) + " bytes";
    }
    send(res, studio::error_answer(res.status, message));
    return httplib::Server::HandlerResponse::Handled;
  }));
  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        try {
          std::rethrow_exception(ep);
        } catch (const InvalidInput& e) {
          send(res, studio::error_answer(400, e.what()));
        } catch (const std::exception& e) {
          send(res, studio::error_answer(500, std::string("internal error: ") + e.what()));
        } catch (...) {
          send(res, studio::error_answer(500, "internal error"));
        }
      });

  server.Get("/", [&](const httplib::Request&, httplib::Response& res) {
    serve_static(root, "index.html", res);
  });
  server.Get("/api/info", [&](const httplib::Request&, httplib::Response& res) {
    send(res, api.handle("info", ""));
  });
  server.Get("/api/files", [&](const httplib::Request&, httplib::Response& res) {
    send(res, dir.empty() ? studio::error_answer(404, "the studio was started without --dir")
                          : list_files(dir));
  });
  server.Get(R"(/api/files/(.+))", [&](const httplib::Request& req, httplib::Response& res) {
    send(res, dir.empty() ? studio::error_answer(404, "the studio was started without --dir")
                          : get_file(dir, req.matches[1]));
  });
  server.Put(R"(/api/files/(.+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (dir.empty()) {
      send(res, studio::error_answer(404, "the studio was started without --dir"));
      return;
    }
    const bool overwrite = req.has_param("overwrite") && req.get_param_value("overwrite") == "1";
    send(res, put_file(dir, req.matches[1], req.body, overwrite));
  });
  server.Post(R"(/api/([a-z]+))", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string route = req.matches[1];
    if (route == "info") {
      send(res, studio::error_answer(404, "GET /api/info (not POST)"));
      return;
    }
    // An addition whose client has gone (closed the page, or the connection) is cancelled at
    // its next progress call instead of running to the end for nobody.
    const int fd = route == "add" ? connection_socket(req.remote_addr, req.remote_port) : -1;
    send(res, api.handle(route, req.body, [fd] { return peer_gone(fd); }));
  });
  server.Get(R"(/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    serve_static(root, req.matches[1], res);
  });

  // SIGINT / SIGTERM: blocked in every thread, taken by one that stops the server, so that
  // listen returns and the process exits 0 with nothing half done.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  errno = 0;
  int port = a.port;
  bool bound = false;
  if (a.port == 0) {
    port = server.bind_to_any_port(a.host);
    bound = port > 0;
  } else {
    bound = server.bind_to_port(a.host, a.port);
  }
  if (!bound) {
    const int err = errno;
    std::string why = err != 0 ? std::strerror(err) : "the address cannot be used";
    throw std::runtime_error("cannot listen on " + a.host + ":" + std::to_string(a.port) + ": " +
                             why + (a.port != 0 ? " (--port 0 picks a free port)" : ""));
  }
  // httplib listens with a backlog of 5: under a burst of connections (50 clients) the kernel's
  // accept queue overflowed and dropped or reset connections while every worker was busy
  // (measured: 4 resets in 3649 requests, ListenOverflows 270). listen() again on the bound socket
  // only raises its backlog.
  if (listening != INVALID_SOCKET) ::listen(listening, SOMAXCONN);
  access.bind_port(port);
  const bool v6 = a.host.find(':') != std::string::npos;
  std::cout << "tpgmm studio: http://" << (v6 ? "[" + a.host + "]" : a.host) << ":" << port << "/"
            << (token.empty() ? "" : "?token=" + token) << std::endl;
  if (!studio::Access::is_loopback(a.host) && a.token.empty() &&
      std::getenv("TPGMM_STUDIO_TOKEN") == nullptr) {
    std::cerr << "tpgmm studio: listening on " << a.host
              << ", not loopback: every request needs the token in the URL above" << std::endl;
  }
  std::cerr << "tpgmm studio: serving "
            << (root.empty() ? "the page compiled into this tpgmm" : "the page in " + root.string())
            << (dir.empty() ? "" : "; files in " + dir.string()) << "; Ctrl-C stops" << std::endl;

  // httplib's stop() does nothing before listen has started, so a signal that arrives early
  // waits for the server to be running (or for listen to have given up).
  std::atomic<bool> listen_returned{false};
  std::thread stopper([&server, &listen_returned, stop_signals] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    while (!listen_returned.load() && !server.is_running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    server.stop();
  });
  const bool ok = server.listen_after_bind();
  // listen returned: either a signal stopped it (the stopper is done) or the socket failed; in
  // the latter case wake the stopper with a signal of its own.
  listen_returned.store(true);
  pthread_kill(stopper.native_handle(), SIGTERM);
  stopper.join();
  std::cerr << "tpgmm studio: stopped" << std::endl;
  return ok ? 0 : 1;
}

}  // namespace

Command add_studio_command(CLI::App& app) {
  auto a = std::make_shared<StudioArgs>();
  auto* studio = app.add_subcommand(
      "studio",
      "Serve the teaching studio: draw demonstrations with the mouse, learn, move the task "
      "parameters, add demonstrations by each technique (docs/STUDIO.md); the orientation "
      "task's files (a riemannian skill, R3 x S3 demonstrations) open in its viewer. The page is "
      "compiled into the tool, so any tpgmm serves it; --static DIR serves a folder instead");
  studio
      ->add_option("--host", a->host,
                   "address to listen on; off loopback every request needs a token (printed "
                   "in the first line's URL)")
      ->capture_default_str();
  studio->add_option("--allow-host", a->allow_hosts,
                     "also answer requests whose Host is NAME (at any port; '.example.org' "
                     "allows its subdomains), e.g. behind a proxy; repeatable");
  studio->add_option("--token", a->token,
                     "require this token (16-256 of A-Z a-z 0-9 - _) in every request; default: "
                     "$TPGMM_STUDIO_TOKEN, else off loopback a random one, on loopback none");
  studio->add_option("--port", a->port, "port to listen on; 0 picks a free one (printed)")
      ->capture_default_str()
      ->check(integer_in(0, 65535));
  studio->add_option("--dir", a->dir,
                     "also save skills and demonstrations to, and open them from, this directory");
  studio
      ->add_option("--static", a->static_dir,
                   "serve the page from this folder (its index.html, studio.js, ...) instead of "
                   "the copy of studio/ compiled into the tool, e.g. to edit the page and reload "
                   "it without rebuilding")
      ->type_name("DIR");
  return {studio, [a] { return run_studio(*a); }};
}

}  // namespace tpgmm::cli
