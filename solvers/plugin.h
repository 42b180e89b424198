// Solver plugins: a shared library that adds solvers to an installed pnpbench at run time, with no build of
// pnpbench of one's own: `pnpbench --plugin ./libmysolvers.so sweep --config my.toml`
// (docs/adding_a_solver.md; examples/plugin/ is one). A plugin's solvers are first-class: sweeps and their
// shards, merge, solve, reproduce, NAME+lm and hybrid-lm's bases take them by name, and `pnpbench --plugin P
// list` lists them.
//
// A plugin is one C entry point, pnpbench_register_solvers, which PNPBENCH_PLUGIN defines:
//
//   #include "solvers/plugin.h"
//   void register_my_solvers(pnpbench::SolverRegistry& registry) {
//     registry.add({"my-solver", "one line for `pnpbench list`", {},
//                   [](const pnpbench::SolverParams&) { return std::make_unique<MySolver>(); }});
//   }
//   PNPBENCH_PLUGIN("my-solvers 1.0", register_my_solvers);
//
// built as a MODULE library that links pnpbench::plugin: the headers and their dependencies' headers, and no
// pnpbench library. The plugin's pnpbench symbols resolve to the host binary's (the pnpbench binary exports
// them), so plugin and host share one registry and one copy of every class; linking pnpbench::pnpbench into a
// plugin would give it copies of its own.
//
// The ABI. Solvers cross the boundary as C++ objects (SolverInfo, std::function, std::unique_ptr<Solver>), so
// a plugin works only with the pnpbench it was built against, compiled with the same C++ library ABI. Both
// sides compute plugin_abi_key() from their own headers, and a plugin whose key differs is refused, naming
// both keys, before it touches the registry. The call structure below is plain C and never changes layout; a
// new handshake would get a new struct_version.
//
// The host records a digest of the plugin's file with each of its solvers (SolverInfo::plugin_digest), which
// enters the solver's digest (SolverRegistry::weights_digest): part files of two builds of a plugin do not
// merge, and `reproduce --cache` never reuses a row of another build.
#pragma once

#include <cstddef>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "solvers/registry.h"
#include "solvers/version.h"
#include "synth/problem.h"

extern "C" {

// What the host and the plugin exchange in the one call of the entry point.
struct pnpbench_plugin_call {
  int struct_version;      // host: kPluginCallVersion; a plugin that speaks another returns at once
  const char* host_abi;    // host: its plugin_abi_key()
  void* registry;          // host: the pnpbench::SolverRegistry* to add to; untouched unless the keys match
  const char* plugin_abi;  // plugin: its plugin_abi_key(), a string that lives as long as the plugin
  const char* plugin_version;  // plugin: its declared version ("my-solvers 1.0"), idem
  char error[1024];            // plugin: why it failed, NUL-terminated, when it returns kPluginFailed
};

// The entry point's type: returns 0 (kPluginOk) when it registered its solvers, kPluginAbiMismatch when the
// keys differ (registry untouched), kPluginFailed with `error` set when registering failed.
typedef int (*pnpbench_register_solvers_fn)(pnpbench_plugin_call* call);
// The entry point itself, defined by the plugin (PNPBENCH_PLUGIN) and looked up by the host with dlsym.
int pnpbench_register_solvers(pnpbench_plugin_call* call);

}  // extern "C"

namespace pnpbench {

constexpr const char* kPluginEntryPoint = "pnpbench_register_solvers";
constexpr int kPluginCallVersion = 1;
// Bumped whenever a type that crosses the boundary changes within a pnpbench version (Solver, SolverInfo,
// SolverRegistry, SolverParams, Estimate, Problem, LevelTuning).
// 2: Solver::solve_batch_from_base, refines_a_base, do_refine_batch; 3: SolverInfo::budget, budget_base and
// Estimate::hypotheses.
constexpr int kPluginAbiVersion = 3;
constexpr int kPluginOk = 0;
constexpr int kPluginAbiMismatch = 1;
constexpr int kPluginFailed = 2;

// The key both sides compare: the pnpbench version and plugin ABI, the C++ library and its ABI, and the sizes
// of the types that cross. `static`, so that the plugin computes its own: an inline function of the plugin
// could resolve to the host's copy and report the host's key.
static inline std::string plugin_abi_key() {
  std::string key = std::string("pnpbench ") + kVersion + " plugin ABI " + std::to_string(kPluginAbiVersion);
#if defined(_LIBCPP_VERSION)
  key += ", libc++ ABI " + std::to_string(_LIBCPP_ABI_VERSION);
#elif defined(__GLIBCXX__)
  key += ", libstdc++ cxx11 ABI " + std::to_string(_GLIBCXX_USE_CXX11_ABI);
#endif
#if defined(_GLIBCXX_DEBUG)
  key += ", _GLIBCXX_DEBUG";
#endif
  key += ", sizes " + std::to_string(sizeof(SolverInfo)) + "/" + std::to_string(sizeof(SolverParams)) + "/" +
         std::to_string(sizeof(Estimate)) + "/" + std::to_string(sizeof(Problem)) + "/" +
         std::to_string(sizeof(LevelTuning));
  return key;
}

namespace plugin_detail {

// The body of the entry point PNPBENCH_PLUGIN defines (static, for the reason plugin_abi_key is): checks the
// handshake, then runs `register_solvers` on the host's registry, turning any exception into kPluginFailed
// with its message, so that nothing unwinds through the C boundary.
template <typename Register>
static inline int run_entry_point(pnpbench_plugin_call* call, const char* version,
                                  Register register_solvers) {
  if (call == nullptr || call->struct_version != kPluginCallVersion) return kPluginAbiMismatch;
  static const std::string key = plugin_abi_key();
  call->plugin_abi = key.c_str();
  call->plugin_version = version;
  if (call->host_abi == nullptr || key != call->host_abi) return kPluginAbiMismatch;
  auto set_error = [call](const char* what) {
    std::strncpy(call->error, what, sizeof call->error - 1);
    call->error[sizeof call->error - 1] = '\0';
  };
  try {
    register_solvers(*static_cast<SolverRegistry*>(call->registry));
    return kPluginOk;
  } catch (const std::exception& e) {
    set_error(e.what());
  } catch (...) {
    set_error("an exception that is not a std::exception");
  }
  return kPluginFailed;
}

}  // namespace plugin_detail

// A plugin the host loaded.
struct PluginInfo {
  std::string path;                  // as given to load_solver_plugin
  std::string version;               // what the plugin declares
  std::string digest;                // of the shared library's bytes (file_digest), 16 hex digits
  std::vector<std::string> solvers;  // the names it registered, in its order
};

// Loads the plugin at `path` (dlopen) and adds its solvers to `registry`, each marked with the plugin
// (SolverInfo::plugin, plugin_digest). All or nothing: on failure the registry is as before, and it throws
// std::runtime_error "plugin 'PATH': ..." naming what is wrong: no such file, not a shared library, no entry
// point, built against another pnpbench (both ABI keys), the entry point failed or threw (its message), a
// solver name already registered (built in, or by another plugin) or malformed (letters, digits, '.', '_',
// '-'; the "+lm" suffix is the registry's), a solver without make(), no solvers at all. The library stays
// loaded: its code backs the solvers.
PluginInfo load_solver_plugin(const std::string& path, SolverRegistry& registry = SolverRegistry::instance());

}  // namespace pnpbench

// Defines the plugin's entry point: VERSION (a string literal, e.g. "my-solvers 1.2") is shown by `list` and
// in errors; then a function or captureless lambda void(pnpbench::SolverRegistry&) that adds the solvers (a
// lambda's commas need no parentheses). Use it once, at namespace scope, in one source file of the plugin.
#define PNPBENCH_PLUGIN(VERSION, ...)                                              \
  extern "C" __attribute__((visibility("default"))) int pnpbench_register_solvers( \
      pnpbench_plugin_call* call) {                                                \
    return ::pnpbench::plugin_detail::run_entry_point(call, VERSION, __VA_ARGS__); \
  }                                                                                \
  static_assert(true, "PNPBENCH_PLUGIN ends with a semicolon")
