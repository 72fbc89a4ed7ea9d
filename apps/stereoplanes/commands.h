// The subcommands: each registers its flags on a CLI11 subcommand and returns the body to run.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace stereoplanes::cli {

/// Registers `stereoplanes synth`; *run is set to its body.
void AddSynthCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes eval disparity|planes|trajectory`.
void AddEvalCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes planes`.
void AddPlanesCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes patches`.
void AddPatchesCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes range calibrate|measure|collect`.
void AddRangeCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes calib`.
void AddCalibCommand(CLI::App& app, std::function<int()>* run);
/// stereoplanes register: the motion between two views from their planar patches.
void AddRegisterCommand(CLI::App& app, std::function<int()>* run);
/// Registers `stereoplanes map`: a planar map and the trajectory of a sequence.
void AddMapCommand(CLI::App& app, std::function<int()>* run);

}  // namespace stereoplanes::cli
