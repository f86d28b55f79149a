// The ingest pipeline shared by `metacell ingest` and `metacell demo`.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metacell/converters.hpp"
#include "metacell/preprocess.hpp"

namespace metacell::tools {

struct IngestOptions {
  std::vector<std::string> inputs;
  std::string output;
  ConvertOptions convert;
  preprocess::Options preprocess;
  format::WriteOptions write;
  std::string compression = "zstd";
  std::int64_t memory_mb = 0;      // 0: a quarter of the physical memory
  std::string partition = "kd";    // kd | morton
  std::string metacell_size;       // cells ("32768") or bytes with a unit ("2MiB"); empty: the default
  bool in_core = false;            // convert the input in memory even when its reader streams (comparisons)
};

struct IngestResult {
  ConversionReport conversion;
  preprocess::Report partition;
  format::StorageSummary storage;
  double seconds_convert = 0;
  double seconds_refine = 0;
  std::int64_t resident_vertex_bytes = 0;
  std::int64_t peak_rss_bytes = 0;
  std::int64_t memory_budget_bytes = 0;
  std::int64_t metacell_cells = 0;  // the target used
  std::int64_t stale_scratch_removed = 0;
};

IngestResult run_ingest(const IngestOptions& options);
nlohmann::json ingest_report_json(const IngestOptions& options, const IngestResult& result);
void print_ingest_report(const IngestOptions& options, const IngestResult& result);

}  // namespace metacell::tools
