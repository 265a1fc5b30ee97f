// The studio's JSON API (docs/STUDIO.md), as plain functions from a request body to an answer so
// that it is tested without a socket: apps/cmd_studio.cpp puts them behind HTTP routes. Stateless
// apart from the running additions' cancel flags: the page sends the skill and demonstrations a
// request needs, and the model is const while it is used, so concurrent requests are safe.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace tpgmm::studio {

struct Answer {
  int status = 200;
  std::string body;  ///< JSON
};

/// Limits on what one request may ask for (GET /api/info reports them).
struct Limits {
  std::size_t body_bytes = 8u << 20;  ///< larger bodies: 413
  int k_max = 50;
  int samples_max = 5000;
  int stroke_points_max = 100000;
};

/// {"error": message} with `status`.
Answer error_answer(int status, const std::string& message);

/// Running additions by job name, so that POST /api/cancel can stop one.
class Jobs {
 public:
  /// Registers `job` (empty: not cancellable) and returns its flag; release() forgets it.
  std::shared_ptr<std::atomic<bool>> start(const std::string& job);
  void release(const std::string& job);
  bool cancel(const std::string& job);

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> running_;
};

class Api {
 public:
  Api(Limits limits, bool has_dir) : limits_(limits), has_dir_(has_dir) {}
  const Limits& limits() const { return limits_; }

  /// Routes of docs/STUDIO.md without the files ones: "info", "demonstration", "fit",
  /// "reproduce", "control", "evaluate", "add", "batch", "cancel". Unknown names: 404. Never
  /// throws: bad input is 400 with the library's message, anything else 500. `client_gone`, when
  /// given, is asked at an addition's progress calls: true cancels it (409), as POST /api/cancel
  /// does.
  Answer handle(const std::string& route, const std::string& body,
                const std::function<bool()>& client_gone = {});

 private:
  Answer info() const;
  Answer demonstration(const std::string& body) const;
  Answer fit(const std::string& body) const;
  Answer reproduce(const std::string& body) const;
  /// The LQT controller over the reproduction (play mode): GMR, the "lqt" entry, A and B.
  Answer control(const std::string& body) const;
  Answer evaluate(const std::string& body) const;
  Answer add(const std::string& body, const std::function<bool()>& client_gone);
  Answer batch(const std::string& body) const;
  Answer cancel(const std::string& body);

  Limits limits_;
  bool has_dir_;
  Jobs jobs_;
};

}  // namespace tpgmm::studio
