// The MPI isosurface driver (paper §4: host + self-scheduled workers).
//
// Rank 0 is the host: it checks the outputs, opens the container, stabs the BBIO tree of the field
// for every isovalue and turns the active meta-cells into jobs (one meta-cell each, read once for
// all its isovalues). Workers ask for a job (one request ahead), read it while a second thread
// marches the previous one, and append the pieces to their scratch file; with --schedule static
// they take fixed contiguous shares instead. At the end the
// host reads the scratch files, welds one surface per isovalue and writes it (temp + rename). With
// one rank the host is its own worker and pieces stay in memory.
#include "driver.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <exception>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "atomic_file.hpp"
#include "handoff.hpp"
#include "cleanup.hpp"
#include "metacell/query.hpp"
#include "schedule.hpp"
#include "scratch.hpp"

namespace metacell::query {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr int kHost = 0;
constexpr int kTagRequest = 1;
constexpr int kTagJob = 2;
constexpr int kTagReport = 3;

// An error that carries the exit code every rank will return.
class RunError : public std::runtime_error {
 public:
  RunError(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

void mpi_check(int rc, const char* call) {
  if (rc == MPI_SUCCESS) return;
  std::array<char, MPI_MAX_ERROR_STRING> text{};
  int length = 0;
  MPI_Error_string(rc, text.data(), &length);
  throw std::runtime_error(std::string("MPI error in ") + call + ": " + std::string(text.data(), static_cast<std::size_t>(length)));
}

void report_error(const std::string& message) { std::cerr << "metacell-query: " << message << std::endl; }

// Runs `step`, turning every exception into a printed message and an exit code.
int guarded(const std::function<void()>& step) {
  try {
    step();
    return 0;
  } catch (const RunError& e) {
    report_error(e.what());
    return e.code();
  } catch (const std::exception& e) {
    report_error(e.what());
    return 1;
  }
}

void wait_politely(MPI_Request& request, const char* call) { mpi_check(format::wait_politely(request), call); }

MPI_Status probe_politely(int source, int tag) {
  MPI_Status status;
  mpi_check(format::probe_politely(source, tag, MPI_COMM_WORLD, status), "MPI_Iprobe");
  return status;
}

int broadcast_code(int code) {
  MPI_Request request;
  mpi_check(MPI_Ibcast(&code, 1, MPI_INT, kHost, MPI_COMM_WORLD, &request), "MPI_Ibcast");
  wait_politely(request, "MPI_Ibcast");
  return code;
}

std::string io_name(format::IoMode io) {
  switch (io) {
    case format::IoMode::serial: return "serial";
    case format::IoMode::independent: return "independent";
    case format::IoMode::collective: return "collective";
  }
  return "?";
}

// --- what workers report ---

struct JobRecord {
  std::int64_t metacell = -1;
  std::int64_t cells = 0;
  double read_seconds = 0;
  double extract_seconds = 0;
  std::int64_t triangles = 0;  // unwelded, over the job's isovalues
  std::int64_t bytes_read = 0;
  std::int64_t compressed_bytes_read = 0;
};

struct WorkerReport {
  int rank = 0;
  std::string scratch;  // empty when the pieces stayed in memory
  std::vector<JobRecord> jobs;
  double busy_seconds = 0;       // read + extract, summed over jobs (they overlap in time)
  double job_phase_seconds = 0;  // first read to last piece written
  double read_seconds = 0;
  double extract_seconds = 0;
  std::int64_t peak_rss_bytes = 0;
  std::vector<std::int64_t> tets_per_iso;
  format::ReadStats stats;
  std::string error;
};

json to_json(const JobRecord& j) {
  return {{"metacell", j.metacell}, {"cells", j.cells}, {"read_seconds", j.read_seconds},
          {"extract_seconds", j.extract_seconds}, {"triangles", j.triangles}, {"bytes_read", j.bytes_read},
          {"compressed_bytes_read", j.compressed_bytes_read}};
}

json to_json(const WorkerReport& r) {
  json jobs = json::array();
  for (const JobRecord& j : r.jobs) jobs.push_back(to_json(j));
  return {{"rank", r.rank},
          {"scratch", r.scratch},
          {"jobs_taken", r.jobs.size()},
          {"busy_seconds", r.busy_seconds},
          {"job_phase_seconds", r.job_phase_seconds},
          {"peak_rss_bytes", r.peak_rss_bytes},
          {"read_seconds", r.read_seconds},
          {"extract_seconds", r.extract_seconds},
          {"tets_per_iso", r.tets_per_iso},
          {"bytes_read", r.stats.bytes_read},
          {"compressed_bytes_read", r.stats.compressed_bytes_read},
          {"metacells_read", r.stats.metacells_read},
          {"error", r.error},
          {"jobs", jobs}};
}

WorkerReport report_from_json(const json& j) {
  WorkerReport r;
  r.rank = j.at("rank");
  r.scratch = j.at("scratch");
  r.busy_seconds = j.at("busy_seconds");
  r.job_phase_seconds = j.at("job_phase_seconds");
  r.peak_rss_bytes = j.at("peak_rss_bytes");
  r.read_seconds = j.at("read_seconds");
  r.extract_seconds = j.at("extract_seconds");
  r.tets_per_iso = j.at("tets_per_iso").get<std::vector<std::int64_t>>();
  r.stats.bytes_read = j.at("bytes_read");
  r.stats.compressed_bytes_read = j.at("compressed_bytes_read");
  r.stats.metacells_read = j.at("metacells_read");
  r.error = j.at("error");
  for (const json& job : j.at("jobs"))
    r.jobs.push_back({job.at("metacell"), job.at("cells"), job.at("read_seconds"), job.at("extract_seconds"),
                      job.at("triangles"), job.at("bytes_read"), job.at("compressed_bytes_read")});
  return r;
}

// --- the worker side ---

using PieceSink = std::function<void(std::uint32_t iso, std::int64_t metacell, SurfacePiece&& piece)>;

struct LoadedJob {
  Job job;
  format::MetaCell metacell;
  JobRecord record;
};

// Reads on the calling thread (HDF5 and MPI stay there) and marches on a second one, so the next
// meta-cell is read while the current one is marched (handoff.hpp). finish() before report().
class Worker {
 public:
  Worker(format::ContainerReader& reader, std::size_t field, const DriverOptions& options, int rank, int fault_rank,
         PieceSink sink)
      : reader_(reader), field_(field), options_(options), fault_rank_(fault_rank), sink_(std::move(sink)),
        marcher_([this](LoadedJob&& job) { march_job(std::move(job)); }) {
    report_.rank = rank;
  }

  void run(const Job& job) {
    const auto t0 = Clock::now();
    if (!started_) started_ = t0;
    const format::ReadStats before = reader_.stats();
    LoadedJob loaded{job, reader_.read_metacell(job.metacell, {field_}), {}};
    const format::ReadStats after = reader_.stats();
    loaded.record = {job.metacell, static_cast<std::int64_t>(loaded.metacell.cells.size()), seconds_since(t0), 0, 0,
                     after.bytes_read - before.bytes_read, after.compressed_bytes_read - before.compressed_bytes_read};
    report_.read_seconds += loaded.record.read_seconds;
    marcher_.push(std::move(loaded));
  }

  // Collective I/O: a worker without work still takes part in every read.
  void idle_read() { reader_.read_metacell(std::nullopt, {field_}); }

  // Waits for the last job's pieces; rethrows a marching failure.
  void finish() {
    marcher_.finish();
    if (started_) report_.job_phase_seconds = seconds_since(*started_);
    report_.jobs = jobs_;
    report_.tets_per_iso = tets_per_iso_;
    report_.extract_seconds = extract_seconds_;
    report_.busy_seconds = busy_seconds_;
  }

  WorkerReport& report() {
    report_.stats = reader_.stats();
    report_.peak_rss_bytes = format::peak_rss_bytes();
    return report_;
  }

 private:
  // On the marching thread: touches only the report's marching fields and the sink.
  void march_job(LoadedJob&& job) {
    const auto t1 = Clock::now();
    JobRecord& record = job.record;
    std::vector<double> isos;
    for (std::uint32_t iso : job.job.isos) isos.push_back(options_.isos.at(iso));
    std::vector<SurfacePiece> pieces = march(job.metacell, 0, isos);
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      const std::uint32_t iso = job.job.isos[k];
      tets_per_iso_[iso] += pieces[k].tets_scanned;
      record.triangles += static_cast<std::int64_t>(pieces[k].triangles.size());
      sink_(iso, job.job.metacell, std::move(pieces[k]));
    }
    record.extract_seconds = seconds_since(t1);
    extract_seconds_ += record.extract_seconds;
    busy_seconds_ += record.read_seconds + record.extract_seconds;
    jobs_.push_back(record);
    inject_fault_for_tests();
  }

  void inject_fault_for_tests() {
    if (options_.test_fault.empty() || report_.rank != fault_rank_ || jobs_.size() != 1) return;
    if (options_.test_fault == "kill") std::raise(SIGKILL);
    throw std::runtime_error("worker rank " + std::to_string(report_.rank) + ": injected fault (--test-worker-fault)");
  }

  format::ContainerReader& reader_;
  std::size_t field_;
  const DriverOptions& options_;
  int fault_rank_;
  PieceSink sink_;
  WorkerReport report_;
  std::optional<Clock::time_point> started_;
  // Written by the marching thread only; copied into the report after finish().
  std::vector<JobRecord> jobs_;
  std::vector<std::int64_t> tets_per_iso_ = std::vector<std::int64_t>(options_.isos.size(), 0);
  double extract_seconds_ = 0, busy_seconds_ = 0;
  Handoff<LoadedJob> marcher_;  // last: its thread starts once everything it uses exists
};

// --- the host's plan ---

struct Plan {
  std::size_t field = 0;
  std::string field_name;
  std::int64_t metacells = 0;
  std::vector<std::vector<std::int64_t>> active;  // per isovalue
  std::vector<Job> jobs;
  double open_seconds = 0;
  double stab_seconds = 0;
};

void check_outputs(const DriverOptions& o, const std::vector<std::filesystem::path>& outputs) {
  for (const auto& out : outputs) {
    const auto folder = out.parent_path().empty() ? std::filesystem::path(".") : out.parent_path();
    if (!std::filesystem::is_directory(folder))
      throw RunError(1, out.string() + ": the output folder " + folder.string() + " does not exist");
    if (std::filesystem::exists(out) && !o.force)
      throw RunError(2, out.string() + ": the output exists; use --force to overwrite it");
    const auto ext = out.extension();
    if (ext != ".ply" && ext != ".vtp") throw RunError(2, out.string() + ": the output must end in .ply or .vtp");
  }
  if (!o.scratch.empty() && !std::filesystem::is_directory(o.scratch))
    throw RunError(1, o.scratch.string() + ": the scratch folder does not exist");
}

Plan make_plan(format::ContainerReader& reader, const DriverOptions& o, double open_seconds) {
  Plan plan;
  plan.open_seconds = open_seconds;
  if (reader.info().fields.empty()) throw RunError(1, o.input.string() + ": the container has no point field");
  plan.field = o.field.empty() ? 0 : reader.field_index(o.field);
  plan.field_name = reader.info().fields[plan.field].name;
  plan.metacells = reader.info().metacells;
  const auto t0 = Clock::now();
  for (double iso : o.isos) plan.active.push_back(reader.stab(plan.field, iso));
  plan.jobs = make_jobs(plan.active);
  plan.stab_seconds = seconds_since(t0);
  return plan;
}

std::filesystem::path scratch_folder(const DriverOptions& o) {
  if (!o.scratch.empty()) return o.scratch;
  return o.output.parent_path().empty() ? std::filesystem::path(".") : o.output.parent_path();
}

// Named after the host's pid, so the host knows every worker's file without being told and can
// remove them all if the run is killed (a worker killed outright cannot clean up after itself).
std::filesystem::path scratch_path(const DriverOptions& o, std::int64_t run_token, int rank) {
  return scratch_folder(o) /
         (".metacell-query." + std::to_string(run_token) + ".rank" + std::to_string(rank) + ".pieces");
}

// The host's safety net for the workers' scratch files.
class ScratchGuard {
 public:
  ScratchGuard(const DriverOptions& o, std::int64_t run_token, int ranks) {
    for (int r = 1; r < ranks; ++r) {
      paths_.push_back(scratch_path(o, run_token, r));
      slots_.push_back(cleanup::add(paths_.back()));
    }
  }
  ~ScratchGuard() {
    for (std::size_t i = 0; i < paths_.size(); ++i) {
      std::error_code ignored;
      std::filesystem::remove(paths_[i], ignored);
      cleanup::forget(slots_[i]);
    }
  }
  ScratchGuard(const ScratchGuard&) = delete;
  ScratchGuard& operator=(const ScratchGuard&) = delete;

 private:
  std::vector<std::filesystem::path> paths_;
  std::vector<int> slots_;
};

// Every output is first written under a staging name, then all are renamed: a failure while
// writing the k-th surface leaves none of them behind.
class StagedOutputs {
 public:
  explicit StagedOutputs(const std::vector<std::filesystem::path>& outputs) : outputs_(outputs) {
    for (const auto& out : outputs_) {
      staged_.push_back(out.parent_path() / ("." + out.filename().string() + ".staged." + std::to_string(::getpid())));
      slots_.push_back(cleanup::add(staged_.back()));
    }
  }
  ~StagedOutputs() {
    for (std::size_t i = 0; i < staged_.size(); ++i) {
      std::error_code ignored;
      if (!committed_) std::filesystem::remove(staged_[i], ignored);
      cleanup::forget(slots_[i]);
    }
  }
  StagedOutputs(const StagedOutputs&) = delete;
  StagedOutputs& operator=(const StagedOutputs&) = delete;

  const std::filesystem::path& staged(std::size_t k) const { return staged_[k]; }
  void commit() {
    for (std::size_t i = 0; i < staged_.size(); ++i) std::filesystem::rename(staged_[i], outputs_[i]);
    committed_ = true;
  }

 private:
  std::vector<std::filesystem::path> outputs_;
  std::vector<std::filesystem::path> staged_;
  std::vector<int> slots_;
  bool committed_ = false;
};

// The message names the output the user asked for, not only its staging name.
void write_surface(const std::filesystem::path& path, const std::filesystem::path& final_name, const Surface& s) {
  try {
    if (final_name.extension() == ".vtp") write_vtp(path, s);
    else write_ply(path, s);
  } catch (const std::runtime_error& e) {
    throw RunError(1, final_name.string() + ": " + e.what());
  }
}

struct MergeResult {
  std::vector<std::int64_t> points, triangles;
  double merge_seconds = 0, write_seconds = 0;
};

// Welds every isovalue's pieces into a surface, several isovalues at once on the host's cores
// (the workers are done by now, so their cores are free); each weld is independent and
// deterministic, so the threads change nothing in the output. Pieces are released as welded.
std::vector<Surface> weld_all(std::vector<std::vector<SurfacePiece>>& pieces_per_iso, bool normals,
                              format::Precision precision) {
  std::vector<Surface> surfaces(pieces_per_iso.size());
  std::vector<std::exception_ptr> failures(pieces_per_iso.size());
  std::atomic<std::size_t> next{0};
  const auto welder = [&] {
    for (std::size_t k = next++; k < surfaces.size(); k = next++) {
      try {
        surfaces[k] = weld(pieces_per_iso[k], precision);
        std::vector<SurfacePiece>().swap(pieces_per_iso[k]);
        if (normals) compute_normals(surfaces[k]);
      } catch (...) {
        failures[k] = std::current_exception();
      }
    }
  };
  const std::size_t threads = std::min<std::size_t>(surfaces.size(), std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::jthread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(welder);
  welder();
  pool.clear();  // joins
  for (const std::exception_ptr& failure : failures)
    if (failure) std::rethrow_exception(failure);
  return surfaces;
}

// Welds, then writes (temp names, renamed together at the end).
MergeResult merge_and_write(std::vector<std::vector<SurfacePiece>>& pieces_per_iso, const DriverOptions& o,
                            const std::vector<std::filesystem::path>& outputs, double read_back_seconds,
                            format::Precision precision) {
  MergeResult result;
  const auto t0 = Clock::now();
  const std::vector<Surface> surfaces = weld_all(pieces_per_iso, o.normals, precision);
  result.merge_seconds = read_back_seconds + seconds_since(t0);
  StagedOutputs staged(outputs);
  const auto t1 = Clock::now();
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    write_surface(staged.staged(k), outputs[k], surfaces[k]);
    result.points.push_back(static_cast<std::int64_t>(surfaces[k].points.size()));
    result.triangles.push_back(static_cast<std::int64_t>(surfaces[k].triangles.size()));
  }
  result.write_seconds = seconds_since(t1);
  staged.commit();
  return result;
}

void write_stats(const DriverOptions& o, const Plan& plan, const std::vector<std::filesystem::path>& outputs,
                 int ranks, const std::vector<WorkerReport>& workers, const format::ReadStats& host_stats,
                 const MergeResult& merged, Clock::time_point start) {
  if (o.stats.empty()) return;
  json j;
  j["input"] = o.input.string();
  j["field"] = plan.field_name;
  j["isovalues"] = o.isos;
  std::vector<std::string> names;
  for (const auto& p : outputs) names.push_back(p.string());
  j["outputs"] = names;
  j["ranks"] = ranks;
  j["workers"] = workers.size();
  j["schedule"] = o.schedule == Schedule::dynamic ? "dynamic" : "static";
  j["io"] = io_name(o.io);
  j["metacells_total"] = plan.metacells;
  std::vector<std::int64_t> active;
  for (const auto& a : plan.active) active.push_back(static_cast<std::int64_t>(a.size()));
  j["metacells_active"] = active;
  j["jobs"] = plan.jobs.size();
  std::int64_t bytes = 0, compressed = 0;
  double read = 0, extract = 0;
  std::vector<std::int64_t> tets(o.isos.size(), 0);
  json per_worker = json::array();
  for (const WorkerReport& w : workers) {
    bytes += w.stats.bytes_read;
    compressed += w.stats.compressed_bytes_read;
    read += w.read_seconds;
    extract += w.extract_seconds;
    for (std::size_t k = 0; k < tets.size() && k < w.tets_per_iso.size(); ++k) tets[k] += w.tets_per_iso[k];
    json entry = to_json(w);
    entry.erase("scratch");
    entry.erase("error");
    per_worker.push_back(entry);
  }
  std::int64_t tets_total = 0;
  for (auto t : tets) tets_total += t;
  j["bytes_read"] = bytes;
  j["compressed_bytes_read"] = compressed;
  j["bbio_blocks_read"] = host_stats.bbio_blocks_read;
  j["bbio_bytes_read"] = host_stats.bbio_bytes_read;
  j["tets_scanned"] = tets_total;
  j["tets_scanned_per_iso"] = tets;
  j["points"] = merged.points;
  j["triangles"] = merged.triangles;
  j["seconds"] = {{"open", plan.open_seconds}, {"stab", plan.stab_seconds}, {"read", read},
                  {"extract", extract},       {"merge", merged.merge_seconds}, {"write", merged.write_seconds},
                  {"total", seconds_since(start)}};
  j["per_worker"] = per_worker;
  AtomicFile file(o.stats, std::ios::out);
  file.stream() << j.dump(2) << "\n";
  file.commit();
}

// --- one rank: host and worker in one process ---

int run_alone(const DriverOptions& o, const std::vector<std::filesystem::path>& outputs, Clock::time_point start) {
  return guarded([&] {
    const auto t0 = Clock::now();
    format::ContainerReader reader(o.input, {o.io, MPI_COMM_SELF});
    const Plan plan = make_plan(reader, o, seconds_since(t0));
    std::vector<std::vector<SurfacePiece>> pieces(o.isos.size());
    Worker worker(reader, plan.field, o, 0, 0, [&](std::uint32_t iso, std::int64_t, SurfacePiece&& piece) {
      pieces[iso].push_back(std::move(piece));
    });
    for (const Job& job : plan.jobs) worker.run(job);
    worker.finish();
    const WorkerReport report = worker.report();
    const MergeResult merged = merge_and_write(pieces, o, outputs, 0.0, reader.info().point_precision);
    write_stats(o, plan, outputs, 1, {report}, reader.stats(), merged, start);
  });
}

// --- several ranks ---

// Polite: a worker waiting for its next job must not spin on a core that the host needs to answer
// and the worker's own marching thread uses (a spinning wait cost ~3 ms of scheduling per job).
std::vector<std::int64_t> receive_int64s(int source, int tag) {
  const MPI_Status status = probe_politely(source, tag);
  int count = 0;
  mpi_check(MPI_Get_count(&status, MPI_INT64_T, &count), "MPI_Get_count");
  std::vector<std::int64_t> data(static_cast<std::size_t>(count));
  mpi_check(MPI_Recv(data.data(), count, MPI_INT64_T, status.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
  return data;
}

void send_int64s(const std::vector<std::int64_t>& data, int dest, int tag) {
  mpi_check(MPI_Send(data.data(), static_cast<int>(data.size()), MPI_INT64_T, dest, tag, MPI_COMM_WORLD), "MPI_Send");
}

void send_report(const WorkerReport& report) {
  const std::string text = to_json(report).dump();
  mpi_check(MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, kHost, kTagReport, MPI_COMM_WORLD),
            "MPI_Send");
}

WorkerReport receive_report(const MPI_Status& probed) {
  int count = 0;
  mpi_check(MPI_Get_count(&probed, MPI_CHAR, &count), "MPI_Get_count");
  std::string text(static_cast<std::size_t>(count), '\0');
  mpi_check(MPI_Recv(text.data(), count, MPI_CHAR, probed.MPI_SOURCE, kTagReport, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
  return report_from_json(json::parse(text));
}

// Self-scheduling: whoever asks gets the next meta-cell; after a failure nobody gets more.
std::vector<WorkerReport> host_dynamic(const Plan& plan, int workers) {
  std::vector<WorkerReport> reports;
  std::size_t next = 0;
  bool failing = false;
  while (static_cast<int>(reports.size()) < workers) {
    const MPI_Status status = probe_politely(MPI_ANY_SOURCE, MPI_ANY_TAG);
    if (status.MPI_TAG == kTagRequest) {
      receive_int64s(status.MPI_SOURCE, kTagRequest);
      const bool stop = failing || next == plan.jobs.size();
      send_int64s(stop ? std::vector<std::int64_t>{-1} : encode_job(plan.jobs[next++]), status.MPI_SOURCE, kTagJob);
    } else if (status.MPI_TAG == kTagReport) {
      reports.push_back(receive_report(status));
      failing = failing || !reports.back().error.empty();
    } else {
      throw std::runtime_error("unexpected message tag " + std::to_string(status.MPI_TAG) + " from rank " +
                               std::to_string(status.MPI_SOURCE));
    }
  }
  return reports;
}

std::vector<WorkerReport> host_collect(int workers) {
  std::vector<WorkerReport> reports;
  while (static_cast<int>(reports.size()) < workers) {
    const MPI_Status status = probe_politely(MPI_ANY_SOURCE, kTagReport);
    reports.push_back(receive_report(status));
  }
  return reports;
}

void broadcast_jobs(std::vector<Job>& jobs) {
  std::vector<std::int64_t> flat = encode_jobs(jobs);
  std::int64_t size = static_cast<std::int64_t>(flat.size());
  mpi_check(MPI_Bcast(&size, 1, MPI_INT64_T, kHost, MPI_COMM_WORLD), "MPI_Bcast");
  flat.resize(static_cast<std::size_t>(size));
  mpi_check(MPI_Bcast(flat.data(), static_cast<int>(size), MPI_INT64_T, kHost, MPI_COMM_WORLD), "MPI_Bcast");
  jobs = decode_jobs(flat);
}

// The request for the next job goes out before this one is read, so the host's answer arrives
// while the worker reads instead of adding a round trip to every job (measured: 0.47-0.59 s job
// phase against 0.37 s for the static split on B2). A worker therefore holds one assigned job
// beyond the one it reads; every request still gets exactly one answer, the last one "no more".
void work_dynamic(Worker& worker) {
  send_int64s({0}, kHost, kTagRequest);
  for (;;) {
    const Job job = decode_job(receive_int64s(kHost, kTagJob));
    if (job.metacell < 0) return;
    send_int64s({0}, kHost, kTagRequest);
    worker.run(job);
  }
}

void work_static(Worker& worker, const std::vector<Job>& jobs, int worker_index, int workers, bool collective) {
  const auto [first, last] = static_share(jobs.size(), static_cast<std::size_t>(worker_index),
                                          static_cast<std::size_t>(workers));
  for (std::size_t i = first; i < last; ++i) worker.run(jobs[i]);
  if (!collective) return;
  // Every worker makes as many read calls as the largest share.
  std::size_t most = 0;
  for (int w = 0; w < workers; ++w) {
    const auto [a, b] = static_share(jobs.size(), static_cast<std::size_t>(w), static_cast<std::size_t>(workers));
    most = std::max(most, b - a);
  }
  for (std::size_t i = last - first; i < most; ++i) worker.idle_read();
}

int run_worker(const DriverOptions& o, std::size_t field, std::int64_t run_token, std::vector<Job>& jobs,
               MPI_Comm workers_comm) {
  int rank = 0, workers = 0, worker_index = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(workers_comm, &workers);
  MPI_Comm_rank(workers_comm, &worker_index);
  const bool collective = o.io == format::IoMode::collective;
  WorkerReport report;
  report.rank = rank;
  std::optional<ScratchWriter> scratch;
  try {
    format::ContainerReader reader(o.input, {o.io, workers_comm});
    scratch.emplace(scratch_path(o, run_token, rank));
    Worker worker(reader, field, o, rank, 1, [&](std::uint32_t iso, std::int64_t metacell, SurfacePiece&& piece) {
      scratch->put(iso, metacell, piece);
    });
    if (o.schedule == Schedule::dynamic) work_dynamic(worker);
    else work_static(worker, jobs, worker_index, workers, collective);
    worker.finish();
    scratch->close();
    report = worker.report();
    report.scratch = scratch->path().string();
  } catch (const std::exception& e) {
    report.error = e.what();
    if (collective) {
      // The other workers are waiting in a collective read that will never complete.
      report_error("worker rank " + std::to_string(rank) + ": " + report.error);
      scratch.reset();
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
  }
  send_report(report);
  // The scratch file must live until the host has read it: the final broadcast says it has.
  return broadcast_code(0);
}

int run_host(const DriverOptions& o, const Plan& plan, format::ContainerReader& reader,
             const std::vector<std::filesystem::path>& outputs, std::int64_t run_token, int ranks,
             Clock::time_point start) {
  const int workers = ranks - 1;
  const ScratchGuard guard(o, run_token, ranks);
  std::vector<WorkerReport> reports;
  try {
    reports = o.schedule == Schedule::dynamic ? host_dynamic(plan, workers) : host_collect(workers);
  } catch (const std::exception& e) {
    // Workers may be blocked waiting for a job that will never come: nothing orderly is left.
    report_error(std::string("host: ") + e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  int code = guarded([&] {
    std::string errors;
    for (const WorkerReport& r : reports)
      if (!r.error.empty()) errors += (errors.empty() ? "" : "; ") + std::string("worker rank ") + std::to_string(r.rank) + ": " + r.error;
    if (!errors.empty()) throw RunError(1, errors);
    const auto t0 = Clock::now();
    std::vector<std::vector<SurfacePiece>> pieces(o.isos.size());
    for (const WorkerReport& r : reports)
      for (StoredPiece& s : read_scratch(r.scratch)) {
        if (s.iso >= pieces.size()) throw std::runtime_error(r.scratch + ": piece for an unknown isovalue");
        pieces[s.iso].push_back(std::move(s.piece));
      }
    const MergeResult merged = merge_and_write(pieces, o, outputs, seconds_since(t0), reader.info().point_precision);
    write_stats(o, plan, outputs, ranks, reports, reader.stats(), merged, start);
  });
  return broadcast_code(code);
}

}  // namespace

std::vector<std::filesystem::path> output_paths(const std::filesystem::path& output, std::size_t isos) {
  if (isos <= 1) return {output};
  std::vector<std::filesystem::path> paths;
  for (std::size_t k = 0; k < isos; ++k)
    paths.push_back(output.parent_path() /
                    (output.stem().string() + "_" + std::to_string(k) + output.extension().string()));
  return paths;
}

int run_driver(const DriverOptions& o) {
  const auto start = Clock::now();
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  const auto outputs = output_paths(o.output, o.isos.size());

  if (ranks == 1) {
    const int code = guarded([&] { check_outputs(o, outputs); });
    return code != 0 ? code : run_alone(o, outputs, start);
  }

  // The host checks and plans alone; everyone learns the verdict before opening anything.
  std::optional<format::ContainerReader> reader;
  Plan plan;
  int code = 0;
  if (rank == kHost) code = guarded([&] {
      check_outputs(o, outputs);
      const auto t0 = Clock::now();
      reader.emplace(o.input, format::OpenOptions{format::IoMode::serial, MPI_COMM_SELF});
      plan = make_plan(*reader, o, seconds_since(t0));
    });
  if (broadcast_code(code) != 0) return code;
  std::array<std::int64_t, 2> setup{static_cast<std::int64_t>(plan.field), static_cast<std::int64_t>(::getpid())};
  mpi_check(MPI_Bcast(setup.data(), 2, MPI_INT64_T, kHost, MPI_COMM_WORLD), "MPI_Bcast");
  const auto [field, run_token] = setup;
  std::vector<Job> jobs = plan.jobs;
  if (o.schedule == Schedule::fixed) broadcast_jobs(jobs);

  MPI_Comm workers_comm = MPI_COMM_NULL;
  mpi_check(MPI_Comm_split(MPI_COMM_WORLD, rank == kHost ? MPI_UNDEFINED : 1, rank, &workers_comm), "MPI_Comm_split");
  if (rank == kHost) return run_host(o, plan, *reader, outputs, run_token, ranks, start);
  code = run_worker(o, static_cast<std::size_t>(field), run_token, jobs, workers_comm);
  MPI_Comm_free(&workers_comm);
  return code;
}

}  // namespace metacell::query
