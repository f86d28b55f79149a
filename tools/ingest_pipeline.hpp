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
};

struct IngestResult {
  ConversionReport conversion;
  preprocess::Report partition;
  double seconds_convert = 0;
};

IngestResult run_ingest(const IngestOptions& options);
nlohmann::json ingest_report_json(const IngestOptions& options, const IngestResult& result);
void print_ingest_report(const IngestOptions& options, const IngestResult& result);

}  // namespace metacell::tools
