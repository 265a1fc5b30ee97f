// libFuzzer target: the studio's request handlers, tpgmm::studio::Api::handle(route, body), as
// apps/cmd_studio.cpp calls them for POST /api/ROUTE (and GET /api/info), without a socket.
//
// Input: byte 0 picks the route, byte 0 % 10 over "info", "demonstration", "fit", "reproduce",
// "evaluate", "add", "batch", "cancel", "nothing" (not a route: 404) and "control"; the rest is
// the body.
// Contract checked: handle() never throws, crashes, leaks or trips a sanitizer; its status is one
// of 200, 201, 400, 404, 409, 413 (500 is the handlers' "internal error": a finding) and its body
// is a JSON object, with an "error" string when the status is not 200/201; "nothing" is 404; a
// skill it answers with (fit, add, batch) passes parse_skill and validate_skill, a drawn
// demonstration passes parse_demonstrations (dim 2, 3 frames), a reproduction has `samples` rows.
//
// Bounds, so that every input runs in well under a second under ASan (a timeout would be an
// honest slow fit, not a finding, unless it is unbounded): the Api's Limits are k_max 6,
// samples_max 300, stroke_points_max 2000, body_bytes 1 MiB (the harness skips bodies beyond
// it, which the server answers 413 before a handler runs; -max_len in scripts/fuzz.sh, 32 KiB, is
// far below); the harness skips bodies whose skill has more than k_max components (the Api bounds K
// only for fit), and caps model addition's options.max_evaluations at 300 (its default is
// 20000: a run with ftol_rel = xtol_rel = 0 then takes tens of seconds under ASan), rewriting
// the body when it is a JSON object asking for method "addition".

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "studio_api.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

namespace {

using json = nlohmann::json;

constexpr const char* kRoutes[] = {"info", "demonstration", "fit",    "reproduce", "evaluate",
                                   "add",  "batch",         "cancel", "nothing",   "control"};
constexpr std::size_t kRouteCount = sizeof(kRoutes) / sizeof(kRoutes[0]);
constexpr int kKMax = 6;
constexpr int kSamplesMax = 300;
constexpr int kMaxEvaluations = 300;

tpgmm::studio::Api& api() {
  static tpgmm::studio::Api a(tpgmm::studio::Limits{1u << 20, kKMax, kSamplesMax, 2000}, false);
  return a;
}

[[noreturn]] void finding(const std::string& route, const tpgmm::studio::Answer& a,
                          const std::string& what) {
  std::fprintf(stderr, "fuzz_studio: /api/%s: %s (status %d, body %.400s)\n", route.c_str(),
               what.c_str(), a.status, a.body.c_str());
  std::abort();
}

// Skips (false) or bounds the body as the header says.
bool bounded(const std::string& route, std::string& body) {
  if (body.size() > api().limits().body_bytes) return false;
  json j = json::parse(body, nullptr, false);
  if (!j.is_object()) return true;
  const auto skill = j.find("skill");
  if (skill != j.end() && skill->is_object()) {
    const auto model = skill->find("model");
    if (model != skill->end() && model->is_object()) {
      const auto priors = model->find("priors");
      if (priors != model->end() && priors->is_array() && priors->size() > kKMax) return false;
    }
  }
  if (route == "add") {
    const auto method = j.find("method");
    const auto options = j.find("options");
    if (method != j.end() && *method == "addition" &&
        (options == j.end() || options->is_null() || options->is_object())) {
      json& o = j["options"];
      if (o.is_null()) o = json::object();
      const auto m = o.find("max_evaluations");
      if (m == o.end() || !m->is_number() || !(m->get<double>() <= kMaxEvaluations)) {
        o["max_evaluations"] = kMaxEvaluations;
        body = j.dump();
      }
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string route = kRoutes[data[0] % kRouteCount];
  std::string body(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (!bounded(route, body)) return 0;
  const tpgmm::studio::Answer a = api().handle(route, body);
  const int s = a.status;
  if (s != 200 && s != 201 && s != 400 && s != 404 && s != 409 && s != 413)
    finding(route, a, "status outside {200, 201, 400, 404, 409, 413}");
  if (route == "nothing" && s != 404) finding(route, a, "an unknown route answered without 404");
  const json j = json::parse(a.body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) finding(route, a, "the body is not a JSON object");
  if (s != 200 && s != 201) {
    if (!j.contains("error") || !j["error"].is_string() || j["error"].get<std::string>().empty())
      finding(route, a, "an error answer without an \"error\" message");
    return 0;
  }
  if (j.contains("skill")) {
    try {
      tpgmm::validate_skill(tpgmm::parse_skill(j["skill"].dump(), "answer"), "answer");
    } catch (const tpgmm::InvalidInput& e) {
      finding(route, a, std::string("the answer's skill is refused: ") + e.what());
    }
  } else if (route == "fit" || route == "add" || route == "batch") {
    finding(route, a, "200 without a skill");
  }
  if (route == "demonstration") {
    const json file = {{"format", "tpgmm.demonstrations"},
                       {"version", 1},
                       {"dim", 2},
                       {"frames", 3},
                       {"demos", json::array({j["demonstration"]})}};
    try {
      tpgmm::parse_demonstrations(file.dump(), "answer");
    } catch (const tpgmm::InvalidInput& e) {
      finding(route, a, std::string("the answer's demonstration is refused: ") + e.what());
    }
  }
  if (route == "reproduce") {
    const json in = json::parse(body);
    const std::size_t T = in.contains("samples") && in["samples"].is_number()
                              ? static_cast<std::size_t>(in["samples"].get<double>())
                              : 200;
    if (!j["mean"].is_array() || j["mean"].size() != T)
      finding(route, a, "a reproduction without `samples` rows");
  }
  return 0;
}
