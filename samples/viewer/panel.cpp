#include "panel.h"

#include <algorithm>
#include <cstdio>
#include <numeric>

#include <imgui.h>

namespace viewer {

using namespace vkadf;

namespace {

void reconstruction(PanelState& s) {
    if (!ImGui::CollapsingHeader("Reconstruction", ImGuiTreeNodeFlags_DefaultOpen)) return;
    for (Mode m : {Mode::trilinear, Mode::pseudo_tricubic, Mode::tricubic}) {
        ImGui::BeginDisabled(!s.can_build_modes && m != s.mode);
        if (ImGui::RadioButton(to_string(m), s.mode == m) && m != s.mode) s.wanted_mode = m;
        ImGui::EndDisabled();
    }
    if (!s.can_build_modes) ImGui::TextDisabled("(an .adf holds one mode; open the mesh for others)");
    ImGui::Checkbox("cull tiles", &s.trace->cull_tiles);
    ImGui::Checkbox("cross clear leaves whole", &s.trace->cross_clear_leaves);
}

void view(PanelState& s) {
    if (!ImGui::CollapsingHeader("View", ImGuiTreeNodeFlags_DefaultOpen)) return;
    static const char* kViews[] = {"shaded",         "normals",           "level heat map",
                                   "steps heat map", "ambient occlusion", "shadow"};
    int current = int(s.trace->view);
    if (ImGui::Combo("view", &current, kViews, IM_ARRAYSIZE(kViews))) s.trace->view = View(current);
}

void effects(PanelState& s) {
    if (!ImGui::CollapsingHeader("Effects", ImGuiTreeNodeFlags_DefaultOpen)) return;
    ImGui::Checkbox("soft shadows", &s.trace->soft_shadows);
    ImGui::Checkbox("ambient occlusion", &s.trace->ambient_occlusion);
    if (s.trace->view != View::shaded) ImGui::TextDisabled("(effects shade the shaded view)");
}

void picking(PanelState& s) {
    if (!ImGui::CollapsingHeader("Instance picking", ImGuiTreeNodeFlags_DefaultOpen)) return;
    if (!s.picking) {
        ImGui::TextDisabled("(no instance target)");
        return;
    }
    ImGui::TextDisabled("click the model (without dragging)");
    ImGui::Checkbox("highlight the picked instance", &s.highlight);
    for (const std::string& line : s.picked) ImGui::TextUnformatted(line.c_str());
}

void frame_times(PanelState& s) {
    if (!ImGui::CollapsingHeader("Frame time", ImGuiTreeNodeFlags_DefaultOpen)) return;
    if (s.frame_ms.empty()) return;
    const float last = s.frame_ms.back();
    const float mean = std::accumulate(s.frame_ms.begin(), s.frame_ms.end(), 0.0f) / float(s.frame_ms.size());
    const float most = *std::max_element(s.frame_ms.begin(), s.frame_ms.end());
    char overlay[64];
    std::snprintf(overlay, sizeof(overlay), "%.2f ms (mean %.2f)", last, mean);
    ImGui::PlotLines("##frame ms", s.frame_ms.data(), int(s.frame_ms.size()), 0, overlay, 0.0f, most * 1.2f,
                     ImVec2(-1.0f, 60.0f));
    ImGui::TextDisabled("%s, last %zu frames", s.clock.c_str(), s.frame_ms.size());
}

}  // namespace

void draw_panel(PanelState& s, float window_height) {
    ImGui::SetNextWindowPos(ImVec2(kPanelX, kPanelY), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(kPanelWidth, std::min(kPanelMaxHeight, window_height - 2.0f * kPanelY)),
                             ImGuiCond_Always);
    ImGui::Begin("vkadf", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize);
    reconstruction(s);
    view(s);
    effects(s);
    picking(s);
    frame_times(s);
    ImGui::End();
}

}  // namespace viewer
