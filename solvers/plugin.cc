#include "solvers/plugin.h"

#include <dlfcn.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <new>
#include <stdexcept>
#include <system_error>

#include "common/parse.h"

namespace pnpbench {

namespace fs = std::filesystem;

namespace {

// A plugin's solver name goes into CSV cells, file names of the reproduce cache and config tables: letters,
// digits, '.', '_' and '-', starting with a letter or digit. "+lm" is the registry's suffix.
std::string name_problem(const std::string& name) {
  if (name.empty()) return "an empty solver name";
  auto alnum = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
  };
  if (!alnum(name[0]))
    return "solver name " + quoted_excerpt(name) + " does not start with a letter or digit";
  for (char c : name)
    if (!alnum(c) && c != '.' && c != '_' && c != '-')
      return "solver name " + quoted_excerpt(name) +
             " has a character other than letters, digits, '.', '_' and '-'";
  return "";
}

// The longest digest a plugin's weights_digest may return: it becomes part of a cache file's name.
constexpr size_t kMaxPluginDigest = 128;

// Empty when `digest` can stand in a part file's digest line and a cache file's name, else what is wrong.
std::string digest_problem(const std::string& digest) {
  if (digest.size() > kMaxPluginDigest)
    return "its digest function returned " + std::to_string(digest.size()) + " characters, more than " +
           std::to_string(kMaxPluginDigest);
  for (char c : digest)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
          c == '_' || c == '-'))
      return "its digest function returned " + quoted_excerpt(digest) +
             ", which has a character other than letters, digits, '.', '_' and '-'";
  return "";
}

}  // namespace

// A plugin's solver as the host holds it: every call forwarded, and whatever escapes the plugin's code
// (a std::exception or any other type: `throw 42` would reach std::terminate in an OpenMP region) comes out
// as a std::runtime_error that names the plugin and the solver, so that a broken plugin is one line.
class PluginSolver final : public Solver {
 public:
  PluginSolver(std::unique_ptr<Solver> inner, std::string origin, std::string name)
      : inner_(std::move(inner)), origin_(std::move(origin)), name_(std::move(name)) {}
  std::string name() const override {
    return guard([&] { return inner_->name(); });
  }
  bool accepts(CorrType type) const override {
    return guard([&] { return inner_->accepts(type); });
  }
  // A std::exception here is a failed problem, as from any solver (the caller turns it into one).
  Estimate solve(const Problem& problem) const override {
    try {
      return inner_->solve(problem);
    } catch (const std::exception&) {
      throw;
    } catch (...) {
      throw std::runtime_error(who() + " threw an exception that is not a std::exception");
    }
  }
  bool refines_a_base() const override {
    return guard([&] { return inner_->refines_a_base(); });
  }

 protected:
  std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                       PoseValidity validity) const override {
    return guard([&] { return inner_->do_solve_batch(problems, threads, validity); });
  }
  std::vector<Estimate> do_refine_batch(const std::vector<const Problem*>& problems,
                                        std::vector<Estimate> base, int threads) const override {
    return guard([&] { return inner_->do_refine_batch(problems, std::move(base), threads); });
  }

 private:
  std::string who() const { return "plugin " + origin_ + ": solver '" + name_ + "'"; }
  template <typename F>
  auto guard(F f) const -> decltype(f()) {
    try {
      return f();
    } catch (const std::bad_alloc&) {
      throw;  // said as "out of memory" by the command
    } catch (const std::exception& e) {
      // The solver's own message names it already ("solver 'NAME' threw ..."): the plugin is added.
      const std::string what = e.what();
      if (what.rfind("solver '" + name_ + "'", 0) == 0)
        throw std::runtime_error("plugin " + origin_ + ": " + what);
      throw std::runtime_error(who() + ": " + what);
    } catch (...) {
      throw std::runtime_error(who() + " threw an exception that is not a std::exception");
    }
  }
  std::unique_ptr<Solver> inner_;
  std::string origin_, name_;
};

namespace {

// The entry `s` of a plugin with its functions wrapped: make() gives a PluginSolver (a null solver, or an
// exception that is not a std::exception, an error naming the plugin and the solver); the digest and the
// tuning say the same of what escapes them, and a digest is checked to be one that a part file and a cache
// file name can hold.
void guard_plugin_entry(SolverInfo& s, const std::string& origin) {
  const std::string who = "plugin " + origin + ": solver '" + s.name + "'";
  const std::string name = s.name;
  s.make = [make = s.make, who, origin, name](const SolverParams& params) -> std::unique_ptr<Solver> {
    std::unique_ptr<Solver> solver;
    try {
      solver = make(params);
    } catch (const std::exception&) {
      throw;  // an option out of range and the like: the registry names the solver
    } catch (...) {
      throw std::runtime_error(who + ": its make function threw an exception that is not a std::exception");
    }
    if (!solver) throw std::runtime_error(who + ": its make function returned no solver (a null pointer)");
    return std::make_unique<PluginSolver>(std::move(solver), origin, name);
  };
  if (s.weights_digest) {
    s.weights_digest = [digest = s.weights_digest, who](const SolverParams& params) {
      std::string d;
      try {
        d = digest(params);
      } catch (const std::exception& e) {
        throw std::runtime_error(who + ": its digest function threw: " + e.what());
      } catch (...) {
        throw std::runtime_error(who +
                                 ": its digest function threw an exception that is not a std::exception");
      }
      const std::string problem = digest_problem(d);
      if (!problem.empty()) throw std::runtime_error(who + ": " + problem);
      return d;
    };
  }
  if (s.tune) {
    s.tune = [tune = s.tune, who](const SolverParams& params, const GeneratorOptions& gen, uint64_t seed,
                                  int threads) {
      try {
        return tune(params, gen, seed, threads);
      } catch (const std::exception& e) {
        throw std::runtime_error(who + ": its tuning threw: " + e.what());
      } catch (...) {
        throw std::runtime_error(who + ": its tuning threw an exception that is not a std::exception");
      }
    };
  }
}

}  // namespace

class PluginLoader {
 public:
  static PluginInfo load(const std::string& path, SolverRegistry& registry);
};

PluginInfo PluginLoader::load(const std::string& path, SolverRegistry& registry) {
  auto fail = [&](const std::string& what) {
    return std::runtime_error("plugin " + quoted_excerpt(path) + ": " + what);
  };
  std::error_code ec;
  if (!fs::exists(path, ec)) throw fail("no such file");
  if (fs::is_directory(path, ec)) throw fail("a directory, not a shared library");
  // dlopen looks a name without '/' up on the library path: the file named is the one meant.
  const std::string file = fs::absolute(path).string();
  dlerror();
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = dlerror();
    throw fail(std::string("cannot load it as a shared library: ") + (why ? why : "dlopen failed"));
  }
  auto entry = reinterpret_cast<pnpbench_register_solvers_fn>(dlsym(handle, kPluginEntryPoint));
  if (entry == nullptr) {
    dlclose(handle);  // nothing of it ran
    throw fail(std::string("not a pnpbench solver plugin: it has no entry point ") + kPluginEntryPoint +
               " (define it with PNPBENCH_PLUGIN, solvers/plugin.h)");
  }
  PluginInfo info;
  info.path = path;
  info.digest = file_digest({file});

  // From here on the library stays loaded, even on failure: its code may back objects already made (a
  // static of the plugin, a registered entry being removed).
  const std::string host_key = plugin_abi_key();
  pnpbench_plugin_call call{};
  call.struct_version = kPluginCallVersion;
  call.host_abi = host_key.c_str();
  call.registry = &registry;
  std::vector<SolverInfo>& infos = registry.infos_;
  const size_t before = infos.size();
  auto rollback = [&] { infos.erase(infos.begin() + static_cast<std::ptrdiff_t>(before), infos.end()); };
  int rc = kPluginFailed;
  try {
    rc = entry(&call);
  } catch (const std::exception& e) {
    rollback();
    throw fail(std::string("its entry point threw: ") + failure_message(e));
  } catch (...) {
    rollback();
    throw fail("its entry point threw an exception that is not a std::exception");
  }
  // The host's check too, so that a hand-written entry point of another version is refused as well.
  const std::string plugin_key = call.plugin_abi ? call.plugin_abi : "";
  if (plugin_key != host_key) {
    rollback();
    throw fail("built against another pnpbench or C++ library (the plugin's ABI: " +
               (plugin_key.empty() ? std::string("unknown") : plugin_key) + "; this pnpbench's: " + host_key +
               "): rebuild it against this pnpbench");
  }
  if (rc != kPluginOk) {
    rollback();
    call.error[sizeof call.error - 1] = '\0';
    const std::string error = call.error;
    throw fail("registering its solvers failed: " +
               (error.empty() ? "its entry point returned " + std::to_string(rc) : error));
  }
  info.version = call.plugin_version ? call.plugin_version : "";
  if (infos.size() == before) throw fail("it registers no solvers");
  const std::string origin = path + (info.version.empty() ? "" : " (version " + info.version + ")");
  for (size_t i = before; i < infos.size(); ++i) {
    SolverInfo& s = infos[i];
    std::string problem = name_problem(s.name);
    if (problem.empty() && !s.make) problem = "solver '" + s.name + "' has no make function";
    if (problem.empty() && !(std::isfinite(s.noiseless_err3d_bound) && s.noiseless_err3d_bound >= 0))
      problem = "solver '" + s.name + "' has a noiseless_err3d_bound that is not a finite number >= 0";
    if (!problem.empty()) {
      rollback();
      throw fail(problem);
    }
    s.plugin = origin;
    s.plugin_digest = info.digest;
    guard_plugin_entry(
        s, quoted_excerpt(path) + (info.version.empty() ? "" : " (version " + info.version + ")"));
    info.solvers.push_back(s.name);
  }
  return info;
}

PluginInfo load_solver_plugin(const std::string& path, SolverRegistry& registry) {
  return PluginLoader::load(path, registry);
}

}  // namespace pnpbench
