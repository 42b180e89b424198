// The learned solvers net-grouped, net-ungrouped and net-ungrouped-wide (Hu et al., CVPR 2020): one forward
// pass of a network trained by `pnpbench train` regresses the pose from the correspondence clusters.
// A weight file records the scene its network was trained on; a solver serves the problems of that scene
// only (its name, camera and keypoints) and refuses any other with a message naming both scenes.
#pragma once

#include <string>
#include <vector>

#include "nets/local_mlp.h"
#include "nets/net_format.h"
#include "solvers/registry.h"

namespace pnpbench {

void register_net_solvers(SolverRegistry& registry);

// Where the shipped weights are looked for, in order: $PNPBENCH_MODELS_DIR alone where it is set; else
// PREFIX/share/pnpbench/models beside an installed binary (PREFIX/bin/..., `cmake --install`), then the
// source tree's results/models/ (a path compiled in).
std::vector<std::string> weights_dirs();
// The shipped weights of an architecture, correspondence type and named scene (synth/scene.h:
// scene_names()): net-ARCH-TYPE.pnw (the paper scene) or net-ARCH-SCENE-TYPE.pnw (reference, planar) in the
// first of those directories that holds it (the last directory's path where none does), and the command that
// makes them. Without a `weights` option a learned solver loads every shipped file of its architecture and
// serves each problem with the one its scene and type fit.
std::string default_weights_path(NetArch arch, CorrType type, const std::string& scene = "paper");
std::string default_weights_command(NetArch arch, CorrType type, const std::string& scene = "paper");

// Batched-inference throughput of a freshly initialised network of `arch` on `problems` problems
// (noise 5 px, 10 % outliers, m = 200): `repeats` timings of one solve_batch over all of them, at the solver
// option `precision`.
std::vector<double> bench_inference(NetArch arch, CorrType type, int problems, int threads, int repeats,
                                    Precision precision);
// Latency at batch 1 of the same network on the same problems: the milliseconds of each of `problems`
// solve_batch calls of one problem each, in order (what a caller that has one image at a time waits).
std::vector<double> bench_latency(NetArch arch, CorrType type, int problems, int threads,
                                  Precision precision);

}  // namespace pnpbench
