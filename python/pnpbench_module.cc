// pnpbench for Python: problems from numpy arrays, problems files or sweep configs, every registered
// solver, the metrics and the sweep engine, through the library calls the CLI makes (experiments/solve.h,
// score.h, sweep.h, summary.h), so that both give the same poses and the same rows. Errors raise ValueError
// (bad arguments, unknown solvers or options, with the CLI's messages) or RuntimeError (unreadable or
// malformed files: "PATH:LINE: ...") or TypeError (an argument of the wrong type). The GIL is released
// while problems are generated, solved or swept, and taken back by solvers written in Python (PythonSolver,
// docs/adding_a_solver.md, "From Python") while they run, on the calling thread, where Ctrl-C reaches them.
// Every file a call writes is checked first under the CLI's rule (check_outputs). One file per topic
// (python/module.h); this one puts them together.
#include "experiments/register_all.h"
#include "python/module.h"
#include "solvers/version.h"

PYBIND11_MODULE(pnpbench, m) {
  using namespace pnpbench::python;
  pnpbench::register_all_solvers();
  m.doc() =
      "pnpbench: classical and learned PnP solvers on the synthetic protocol of Hu et al. (CVPR 2020), the "
      "library of the pnpbench command line (README, \"Python\").";
  m.attr("__version__") = pnpbench::kVersion;
  add_problems(m);
  add_solvers(m);
  add_scoring(m);
  add_sweeps(m);
  add_files(m);
  for (const char* name : {"Problem", "SolverInput", "Estimate", "PythonSolver"})
    guard_creation(m.attr(name));
}
