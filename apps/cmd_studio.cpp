// `tpgmm studio`: the teaching studio's HTTP server (docs/STUDIO.md). The page (studio/, found in
// the source tree or the install prefix) and the JSON API of apps/studio_api.cpp, served by
// cpp-httplib; plus, with --dir, files in one directory. Stops cleanly on SIGINT and SIGTERM.

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "cli.hpp"
#include "studio_api.hpp"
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
  std::string host = "127.0.0.1", dir;
  int port = 8080;
};

void send(httplib::Response& res, const studio::Answer& a) {
  res.status = a.status;
  res.set_content(a.body, "application/json");
}

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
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

void serve_static(const fs::path& root, const std::string& name, httplib::Response& res) {
  const fs::path p = root / name;
  if (!plain_name(name) || !regular_file_here(p)) {
    send(res, studio::error_answer(404, "no file /" + name + " in the studio"));
    return;
  }
  res.set_content(read_text_file(p.string()), content_type(name));
  res.set_header("Cache-Control", "no-cache");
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
  const fs::path root = find_resource("studio");
  if (root.empty() || !regular_file_here(root / "index.html")) {
    throw std::runtime_error(
        "the studio's page (studio/index.html) was found neither beside "
        "this build nor in <prefix>/share/tpgmm/studio");
  }
  fs::path dir;
  if (!a.dir.empty()) {
    std::error_code ec;
    if (!fs::is_directory(a.dir, ec)) throw InvalidInput("--dir " + a.dir + " is not a directory");
    dir = fs::canonical(a.dir);
  }
  if (!is_loopback(a.host)) {
    std::cerr << "tpgmm studio: warning: listening on " << a.host
              << ", not loopback: the studio has no authentication; anyone who can reach this "
                 "address can use it"
              << (dir.empty() ? "" : " and write files in --dir") << "\n";
  }

  studio::Limits limits;
  studio::Api api(limits, !dir.empty());
  httplib::Server server;
  server.set_payload_max_length(limits.body_bytes);
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second studio on a
  // busy port would bind too and share its connections instead of failing.
  // TCP_NODELAY (accepted sockets inherit it): httplib writes an answer's headers and body
  // separately, and on a kept-alive connection Nagle + the browser's delayed ACK held every answer
  // ~40 ms (a live drag at 20 frames a second). A 1 s keep-alive: an idle browser connection
  // held a SIGTERM stop for httplib's default 5 s.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  });
  server.set_keep_alive_timeout(1);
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
    send(res, api.handle(route, req.body));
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
  const bool v6 = a.host.find(':') != std::string::npos;
  std::cout << "tpgmm studio: http://" << (v6 ? "[" + a.host + "]" : a.host) << ":" << port << "/"
            << std::endl;
  std::cerr << "tpgmm studio: serving " << root.string()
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
      "parameters, add demonstrations by each technique (docs/STUDIO.md)");
  studio
      ->add_option("--host", a->host,
                   "address to listen on (not loopback: anyone who reaches it can use the "
                   "studio, which has no authentication)")
      ->capture_default_str();
  studio->add_option("--port", a->port, "port to listen on; 0 picks a free one (printed)")
      ->capture_default_str()
      ->check(integer_in(0, 65535));
  studio->add_option("--dir", a->dir,
                     "also save skills and demonstrations to, and open them from, this directory");
  return {studio, [a] { return run_studio(*a); }};
}

}  // namespace tpgmm::cli
