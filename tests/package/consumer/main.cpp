// Uses a type from core and a function from synth: exits 0 when the installed package works.
#include <cstdio>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/synth/synth.h"

int main() {
  stereoplanes::synth::SynthOptions o;
  o.width = 64;
  o.height = 48;
  o.fx = 50;
  o.supersample = 1;
  const auto frame = stereoplanes::synth::RenderFrame(stereoplanes::synth::MakeScene(o), 0);
  const auto dp = stereoplanes::ToDisparityPlane(frame.scene.planes.at(0).plane_in_cam,
                                                 frame.scene.calibration);
  std::printf("planes %zu, first disparity c %.3f\n", frame.scene.planes.size(), dp ? dp->c : 0.0);
  return frame.scene.planes.empty() ? 1 : 0;
}
