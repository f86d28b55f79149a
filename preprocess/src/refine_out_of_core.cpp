// Refinement pass by pass through scratch files: each pass reads the previous tets twice (edges,
// then children) and writes 8x as many; only the points, fields and sorted edges stay in memory.
#include "metacell/preprocess.hpp"

namespace metacell::preprocess {

std::unique_ptr<TetFile> refine_out_of_core(TetMesh& vertices, const TetSource& tets, int passes, ScratchDir& scratch) {
  if (passes < 1) throw std::invalid_argument("refine_out_of_core: at least one pass");
  std::unique_ptr<TetFile> current;
  for (int pass = 0; pass < passes; ++pass) {
    auto next = std::make_unique<TetFile>(scratch.file("refined"));
    refine_once_streamed(vertices, current ? current->source() : tets, [&](TetBatch children) { next->append(children); });
    next->close();
    current = std::move(next);  // the previous pass's file is removed here
  }
  return current;
}


}  // namespace metacell::preprocess
