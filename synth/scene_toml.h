// The scene of a config file (docs/reference.md, "Scenes"), one reader for the sweep configs
// (experiments/config.cc) and the training configs (nets/train_config.cc): the top-level key `preset`
// (a named scene: paper, reference, planar) or a [scene] table, never both; neither is the paper's scene.
// Every error is a std::runtime_error "SOURCE: what" naming the key (scene.camera.fx, ...).
#pragma once

#include <toml++/toml.h>

#include <string>

#include "synth/scene.h"
#include "synth/scene_family.h"

namespace pnpbench {

Scene read_config_scene(const toml::table& root, const std::string& source);

// A [scene] table: its `preset` (default paper) gives every value that the table does not; `name` (default
// "custom") must not be a preset's unless the table leaves that preset's scene as it is.
Scene read_scene_table(const toml::table& table, const std::string& source);

// A [family] table (synth/scene_family.h): every key optional, defaulting to SceneFamily's; checked.
SceneFamily read_scene_family(const toml::table& table, const std::string& source);

}  // namespace pnpbench
