#include "solvers/plugin.h"

#include <dlfcn.h>

#include <cmath>
#include <filesystem>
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
    info.solvers.push_back(s.name);
  }
  return info;
}

PluginInfo load_solver_plugin(const std::string& path, SolverRegistry& registry) {
  return PluginLoader::load(path, registry);
}

}  // namespace pnpbench
