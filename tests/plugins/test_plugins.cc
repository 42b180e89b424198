// The solver plugins of tests/test_plugin.cc, one source built once per kind (TEST_PLUGIN_KIND): a good one
// (in two versions), one for each way a plugin can fail to load, and a hostile one whose solvers load but
// break when used.
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include "solvers/plugin.h"

namespace {

using pnpbench::SolverInfo;
using pnpbench::SolverParams;
using pnpbench::SolverRegistry;

#define TEST_PLUGIN_IS(kind) (TEST_PLUGIN_KIND == TEST_PLUGIN_##kind)
#define TEST_PLUGIN_GOOD 1
#define TEST_PLUGIN_THROWS 2
#define TEST_PLUGIN_DUPLICATE 3
#define TEST_PLUGIN_BAD_NAME 4
#define TEST_PLUGIN_NONE 5
#define TEST_PLUGIN_FOREIGN_ABI 6
#define TEST_PLUGIN_FAILS 7
#define TEST_PLUGIN_NO_ENTRY 8
#define TEST_PLUGIN_HOSTILE 9

// test-epnp: EPnP on every correspondence with a rotation of 0 or (option `flip` = 1) 180 degrees about the
// camera's z axis: deterministic, and tellable apart from the host's epnp-all by its numbers when flipped.
// It makes its base through the host's registry, as a composite plugin solver does.
class TestEpnp final : public pnpbench::Solver {
 public:
  TestEpnp(std::unique_ptr<pnpbench::Solver> base, bool flip) : base_(std::move(base)), flip_(flip) {}
  std::string name() const override { return "test-epnp"; }
  bool accepts(pnpbench::CorrType type) const override { return base_->accepts(type); }
  pnpbench::Estimate solve(const pnpbench::Problem& problem) const override {
    pnpbench::Estimate e = base_->solve(problem);
    if (e.success && flip_) {
      const Eigen::Matrix3d z = Eigen::Vector3d(-1, -1, 1).asDiagonal();
      e.R = z * e.R;
      e.t = z * e.t;
    }
    return e;
  }

 private:
  std::unique_ptr<pnpbench::Solver> base_;
  bool flip_;
};

[[maybe_unused]] void register_good(SolverRegistry& registry) {
  SolverInfo info;
  info.name = "test-epnp";
  info.description = "test plugin: epnp-all, optionally flipped (flip = 0 | 1)";
  info.option_keys = {"flip"};
  info.make = [&registry](const SolverParams& p) -> std::unique_ptr<pnpbench::Solver> {
    return std::make_unique<TestEpnp>(registry.make("epnp-all"), p.get_int("flip", 0, 0, 1) == 1);
  };
  registry.add(std::move(info));
}

// The hostile plugin's solvers, each broken in one way that must not crash the host: a solve that throws an
// int, a make that returns null or throws an int, digests that throw (a std::exception, an int) or return
// what no part file can hold. Each is otherwise epnp-all.
[[maybe_unused]] void register_hostile(SolverRegistry& registry) {
  class ThrowsInt final : public pnpbench::Solver {
   public:
    std::string name() const override { return "hostile-throws-int"; }
    bool accepts(pnpbench::CorrType) const override { return true; }
    pnpbench::Estimate solve(const pnpbench::Problem&) const override { throw 42; }
  };
  const auto epnp = [&registry](const SolverParams&) { return registry.make("epnp-all"); };
  registry.add({"hostile-throws-int",
                "test plugin: solve() throws 42",
                {},
                [](const SolverParams&) -> std::unique_ptr<pnpbench::Solver> {
                  return std::make_unique<ThrowsInt>();
                }});
  registry.add({"hostile-null", "test plugin: make() returns null", {}, [](const SolverParams&) {
                  return std::unique_ptr<pnpbench::Solver>();
                }});
  registry.add({"hostile-make-int",
                "test plugin: make() throws 42",
                {},
                [](const SolverParams&) -> std::unique_ptr<pnpbench::Solver> { throw 42; }});
  SolverInfo digest_throws{"hostile-digest-throws", "test plugin: its digest throws", {}, epnp};
  digest_throws.weights_digest = [](const SolverParams&) -> std::string {
    throw std::runtime_error("no weights here");
  };
  registry.add(std::move(digest_throws));
  SolverInfo digest_int{"hostile-digest-int", "test plugin: its digest throws 42", {}, epnp};
  digest_int.weights_digest = [](const SolverParams&) -> std::string { throw 42; };
  registry.add(std::move(digest_int));
  SolverInfo digest_bad{"hostile-digest-bad", "test plugin: its digest holds a line break", {}, epnp};
  digest_bad.weights_digest = [](const SolverParams&) -> std::string { return "ab\n# name other"; };
  registry.add(std::move(digest_bad));
}

}  // namespace

#if TEST_PLUGIN_IS(GOOD)
PNPBENCH_PLUGIN("test-plugin " TEST_PLUGIN_VERSION, register_good);
#elif TEST_PLUGIN_IS(THROWS)
PNPBENCH_PLUGIN("test-plugin throws", [](SolverRegistry& registry) {
  register_good(registry);  // added, then taken back by the host
  throw std::runtime_error("cannot find my licence file");
});
#elif TEST_PLUGIN_IS(DUPLICATE)
PNPBENCH_PLUGIN("test-plugin duplicate", [](SolverRegistry& registry) {
  register_good(registry);
  registry.add({"ransac-epnp", "a second ransac-epnp", {}, nullptr});
});
#elif TEST_PLUGIN_IS(BAD_NAME)
PNPBENCH_PLUGIN("test-plugin bad name", [](SolverRegistry& registry) {
  registry.add({"my/solver", "a name with a slash", {}, [](const SolverParams&) {
                  return std::unique_ptr<pnpbench::Solver>();
                }});
});
#elif TEST_PLUGIN_IS(NONE)
PNPBENCH_PLUGIN("test-plugin none", [](SolverRegistry&) {});
#elif TEST_PLUGIN_IS(FOREIGN_ABI)
// An entry point of a plugin built against another pnpbench, written out by hand: it says it succeeded.
extern "C" __attribute__((visibility("default"))) int pnpbench_register_solvers(pnpbench_plugin_call* call) {
  call->plugin_abi = "pnpbench 0.0 plugin ABI 0";
  call->plugin_version = "test-plugin foreign";
  return pnpbench::kPluginOk;
}
#elif TEST_PLUGIN_IS(FAILS)
// An entry point that returns failure with its reason, written out by hand.
extern "C" __attribute__((visibility("default"))) int pnpbench_register_solvers(pnpbench_plugin_call* call) {
  static const std::string key = pnpbench::plugin_abi_key();
  call->plugin_abi = key.c_str();
  call->plugin_version = "test-plugin fails";
  std::snprintf(call->error, sizeof call->error, "%s", "no GPU found");
  return pnpbench::kPluginFailed;
}
#elif TEST_PLUGIN_IS(HOSTILE)
PNPBENCH_PLUGIN("test-plugin hostile", register_hostile);
#elif TEST_PLUGIN_IS(NO_ENTRY)
// A shared library, but no plugin.
extern "C" __attribute__((visibility("default"))) int some_other_function() { return 42; }
#else
#error "TEST_PLUGIN_KIND is not one of the kinds"
#endif
