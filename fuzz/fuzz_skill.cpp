// libFuzzer target: the skill reader (tpgmm::parse_skill) on arbitrary bytes.
// Contract checked: it returns a valid skill or throws tpgmm::InvalidInput; any other exception,
// a crash, a sanitizer report or a failed round trip is a finding. An accepted skill must pass
// validate_skill, write back (skill_to_json) and read again to the same model, memory and history.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tpgmm::Skill skill;
  try {
    skill = tpgmm::parse_skill(text, "fuzz.json");
  } catch (const tpgmm::InvalidInput&) {
    return 0;  // rejected with a message
  }
  tpgmm::validate_skill(skill, "accepted skill");  // throws (uncaught: a finding) if not valid
  const tpgmm::Skill back = tpgmm::parse_skill(tpgmm::skill_to_json(skill), "round trip");
  if (!(back.model == skill.model) || !(back.memory == skill.memory) ||
      !(back.history == skill.history) || back.fit.iterations != skill.fit.iterations ||
      back.fit.converged != skill.fit.converged || back.fit.stop != skill.fit.stop ||
      back.fit.loglik != skill.fit.loglik || back.fit.loglik_trace != skill.fit.loglik_trace ||
      back.fit.reg != skill.fit.reg) {
    std::fprintf(stderr, "fuzz_skill: the round trip changed the skill\n");
    std::abort();
  }
  return 0;
}
