// The viewer's Dear ImGui panel: reconstruction, view, effects, the picked instance and a plot
// of recent frame times. It edits what the keys edit (the trace options, the wanted mode); the
// viewer applies a mode change between frames, as it does for the keys 1, 2 and 3.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vkadf/adf.h"
#include "vkadf/tracer.h"

namespace viewer {

// The panel's window, in pixels from the top left, fixed so that it never covers more than
// this (tests/test_viewer.cpp holds the pixels outside it to `vkadf render`).
inline constexpr float kPanelX = 8.0f, kPanelY = 8.0f, kPanelWidth = 270.0f, kPanelMaxHeight = 470.0f;

struct PanelState {
    vkadf::Mode mode = vkadf::Mode::pseudo_tricubic;
    bool can_build_modes = false;  // a mesh was opened: every mode can be built; else only `mode`
    std::optional<vkadf::Mode> wanted_mode;
    vkadf::TraceOptions* trace = nullptr;
    // Picking: the last click's pixel and what the viewer found there, one line each.
    bool picking = false;  // the instance target is traced
    std::vector<std::string> picked;
    bool highlight = true;  // tint the picked instance
    // Recent frame times, oldest first, and what measured them.
    std::vector<float> frame_ms;
    std::string clock;
};

void draw_panel(PanelState& state, float window_height);

}  // namespace viewer
