// Runtime of the foundation's hot paths, with OpenCV's StereoSGBM on the same rendered pair in
// the same run as the yardstick (quote ratios, not absolute times: machines here are noisy).
//   make bench    or    build/bench/bench_foundation --benchmark_filter=Render
#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include "stereoplanes/eval/disparity_eval.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;

const synth::RenderedFrame& Frame() {
  static const synth::RenderedFrame f = [] {
    synth::SynthOptions o;  // 640x480 room, the demo's scene
    return synth::RenderFrame(synth::MakeScene(o), 0);
  }();
  return f;
}

void BM_RenderRoom(benchmark::State& state) {
  cv::setNumThreads(1);
  synth::SynthOptions o;
  o.width = static_cast<int>(state.range(0));
  o.height = o.width * 3 / 4;
  o.supersample = static_cast<int>(state.range(1));
  const synth::SynthScene scene = synth::MakeScene(o);
  for (auto _ : state) benchmark::DoNotOptimize(synth::RenderFrame(scene, 0));
  state.SetLabel("single thread");
}
BENCHMARK(BM_RenderRoom)
    ->Args({320, 1})
    ->Args({640, 1})
    ->Args({640, 3})
    ->Unit(benchmark::kMillisecond);

void BM_EvaluateDisparity(benchmark::State& state) {
  const auto& f = Frame();
  const eval::DisparityEvalOptions o;
  for (auto _ : state) {
    const auto masks = eval::DeriveDisparityMasks(f.disparity_left, f.disparity_right, o);
    benchmark::DoNotOptimize(eval::EvaluateDisparity(f.disparity_left, f.disparity_left, masks, o));
  }
}
BENCHMARK(BM_EvaluateDisparity)->Unit(benchmark::kMillisecond);

// The peer every later benchmark is compared against: StereoSGBM with the settings of
// ../shared/tools/peer_sgbm.py, single thread, on the same 640x480 pair.
void BM_StereoSgbmPeer(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto& f = Frame();
  const int ndisp = 128;
  auto sgbm = cv::StereoSGBM::create(0, ndisp, 5, 8 * 3 * 25, 32 * 3 * 25, 1, 0, 10, 100, 2,
                                     cv::StereoSGBM::MODE_SGBM);
  cv::Mat disp;
  for (auto _ : state) {
    sgbm->compute(f.left, f.right, disp);
    benchmark::DoNotOptimize(disp.data);
  }
  state.SetLabel("single thread, 128 disparities");
}
BENCHMARK(BM_StereoSgbmPeer)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
