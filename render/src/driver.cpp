// driver.cpp — the metacell-render command: options, tile self-scheduling over MPI, output files.
//
// One rank renders everything. With N >= 2 ranks, rank 0 hosts: it hands out one tile at a time
// to whichever worker asks (paper §4: self-scheduling) and assembles the image, and it renders
// tiles itself on a second thread (the host's scheduling is a few messages per tile, so leaving
// its core idle would waste half of a two-core machine). Workers open the container with
// independent MPI-IO and read only the meta-cells their tiles need. Tiles go out along runs of a
// Hilbert curve (TileSchedule), so each renderer's tiles neighbour each other and its kept
// meta-cells are reused. A tile's pixels do not depend on which rank renders it, so the image is
// the same for every N. `--schedule static` fixes the assignment instead: tile k goes to renderer
// k mod N (round-robin, renderer 0 being the host); the request/answer exchange is the same, only
// the host's choice of tile differs.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <mutex>
#include <optional>
#include <thread>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

constexpr int kExitError = 1, kExitBadInput = 2, kExitOutputExists = 3;
constexpr int kTagRequest = 1, kTagAssign = 2, kTagWorkerSummary = 3;
constexpr int kTilesAhead = 1;  // tiles a worker asks for beyond the one it renders
constexpr int kHeader = 15;  // doubles before the pixels in a tile result

struct Options {
  std::string input, output, field, tf = "grayscale-ramp", size = "512x512", tiles = "auto", camera_file;
  std::string background = "0,0,0", float_output, stats_output;
  std::string kernel = "exact", schedule = "dynamic";
  int preint_size = 256;
  std::string test_fault;  // tests only: "kill" or "throw" in worker rank 1 after its first tile
  double azimuth = 0, elevation = 0, zoom = 1, cutoff = 0.999, opacity_scale = 1;
  int views = 1, cache_mb = 80, scratch_mb = 4096;
  std::string scratch_dir;
  bool ortho = false, reference = false, force = false, alpha = false, tet_clip = false, read_invisible = false;
};

std::pair<int, int> parse_pair(const std::string& text, const char* what) {
  int a = 0, b = 0;
  char x = 0;
  std::istringstream in(text);
  if (!(in >> a >> x >> b) || (x != 'x' && x != 'X') || a <= 0 || b <= 0 || a > 16384 || b > 16384 || !in.eof())
    throw RenderError(std::string(what) + ": expected WxH with positive integers (at most 16384), got '" + text + "'");
  return {a, b};
}

Vec3 parse_background(const std::string& text) {
  Vec3 c{};
  char comma1 = 0, comma2 = 0;
  std::istringstream in(text);
  if (!(in >> c[0] >> comma1 >> c[1] >> comma2 >> c[2]) || comma1 != ',' || comma2 != ',')
    throw RenderError("--background: expected R,G,B, got '" + text + "'");
  const bool bytes = c[0] > 1 || c[1] > 1 || c[2] > 1;  // 0..255 given
  for (double& v : c) {
    if (bytes) v /= 255;
    if (!(v >= 0 && v <= 1)) throw RenderError("--background: components must be in 0..1 or 0..255");
  }
  return c;
}

std::filesystem::path view_name(const std::string& file, int view, int views) {
  if (views <= 1) return file;
  const std::filesystem::path p(file);
  return p.parent_path() / (p.stem().string() + "_" + std::to_string(view) + p.extension().string());
}

// Everything every rank derives identically from the options and the container.
struct Job {
  Options opt;
  int width = 0, height = 0;
  RenderOptions render;
  Vec3 background{};
  std::size_t field = 0;
  TransferFunction tf;
  std::vector<Camera> cameras;
  bool static_schedule = false;
};

// The default tile edge: per tile, pixel lists stay small (their memory is the tile's), while a
// kept meta-cell serves fewer, larger tiles, so fewer are read again (six B2 views at 512x512 read
// 921 meta-cells with 64-pixel tiles, 1113 with 32-pixel ones, at the same cache size).
constexpr int kAutoTile = 64;

Job prepare_job(const Options& opt, const format::ContainerReader& reader) {
  Job job;
  job.opt = opt;
  std::tie(job.width, job.height) = parse_pair(opt.size, "--size");
  if (opt.tiles == "auto") {  // tiles of about kAutoTile pixels
    job.render.tiles_x = std::max(1, (job.width + kAutoTile / 2) / kAutoTile);
    job.render.tiles_y = std::max(1, (job.height + kAutoTile / 2) / kAutoTile);
  } else {
    std::tie(job.render.tiles_x, job.render.tiles_y) = parse_pair(opt.tiles, "--tiles");
  }
  job.render.opacity_cutoff = opt.cutoff;
  job.render.face_sweep = !opt.tet_clip;
  job.render.skip_invisible = !opt.read_invisible;
  job.render.cache_bytes = static_cast<std::size_t>(opt.cache_mb) << 20;
  job.render.spill_bytes = static_cast<std::uint64_t>(opt.scratch_mb) << 20;
  job.render.spill_dir = opt.scratch_dir;
  if (!opt.scratch_dir.empty() && !std::filesystem::is_directory(opt.scratch_dir))
    throw RenderError("--scratch-dir " + opt.scratch_dir + ": not a directory");
  job.render.kernel = parse_kernel(opt.kernel);
  if (opt.preint_size < 2 || opt.preint_size > PreintegrationTable::kMaxSize)
    throw RenderError("--preint-size: expected 2.." + std::to_string(PreintegrationTable::kMaxSize));
  job.render.preint_size = opt.preint_size;
  job.static_schedule = opt.schedule == "static";
  job.background = parse_background(opt.background);
  const auto& info = reader.info();
  if (info.fields.empty()) throw RenderError(opt.input + ": the container has no point field");
  job.field = opt.field.empty() ? 0 : reader.field_index(opt.field);
  job.tf = resolve_transfer_function(opt.tf, info.fields[job.field].min, info.fields[job.field].max);
  if (!(std::isfinite(opt.opacity_scale) && opt.opacity_scale > 0))
    throw RenderError("--opacity-scale: expected a finite number > 0");
  job.tf.scale_opacity(opt.opacity_scale);
  Camera base = opt.camera_file.empty() ? default_camera(info.bounds) : load_camera(opt.camera_file);
  if (opt.ortho) base.orthographic = true;
  if (opt.views < 1 || opt.views > 360) throw RenderError("--views: expected 1..360");
  for (int v = 0; v < opt.views; ++v) job.cameras.push_back(orbit(base, opt.azimuth + 60.0 * v, opt.elevation, opt.zoom));
  for (int v = 0; v < opt.views; ++v)
    for (const auto& out : {opt.output, opt.float_output})
      if (!out.empty() && !opt.force && std::filesystem::exists(view_name(out, v, opt.views)))
        throw std::filesystem::filesystem_error("exists (use --force to replace it)", view_name(out, v, opt.views),
                                                std::make_error_code(std::errc::file_exists));
  return job;
}

struct TileRecord {
  int view = 0, tile = 0, worker = 0;
  Tile box;
  TileStats stats;
  double seconds = 0;
};

std::vector<double> pack_stats(int view, int tile, const TileStats& s, double seconds) {
  return {double(view), double(tile), double(s.metacells_overlapping), double(s.metacells_invisible),
          double(s.metacells_read), double(s.bytes_read), double(s.fragments), double(s.compositing_passes),
          s.seconds_read, s.seconds_project, s.seconds_composite, seconds, double(s.metacells_loaded),
          double(s.metacells_restored), double(s.bytes_restored)};
}

TileRecord unpack_stats(const double* h, int worker, const std::vector<Tile>& tiles) {
  TileRecord r;
  r.view = int(h[0]);
  r.tile = int(h[1]);
  r.worker = worker;
  r.box = tiles.at(static_cast<std::size_t>(r.tile));
  r.stats.metacells_overlapping = std::int64_t(h[2]);
  r.stats.metacells_invisible = std::int64_t(h[3]);
  r.stats.metacells_read = std::int64_t(h[4]);
  r.stats.bytes_read = std::int64_t(h[5]);
  r.stats.fragments = std::int64_t(h[6]);
  r.stats.compositing_passes = std::int64_t(h[7]);
  r.stats.seconds_read = h[8];
  r.stats.seconds_project = h[9];
  r.stats.seconds_composite = h[10];
  r.seconds = h[11];
  r.stats.metacells_loaded = std::int64_t(h[12]);
  r.stats.metacells_restored = std::int64_t(h[13]);
  r.stats.bytes_restored = std::int64_t(h[14]);
  return r;
}

void copy_tile(const Tile& t, const double* src, Image& image) {
  std::size_t k = 0;
  for (int y = t.y0; y < t.y1; ++y)
    for (int x = t.x0; x < t.x1; ++x, k += 4)
      for (std::size_t c = 0; c < 4; ++c)
        image.rgba[4 * (std::size_t(y) * std::size_t(image.width) + std::size_t(x)) + c] = static_cast<float>(src[k + c]);
}

Image blank(int w, int h) { return {w, h, std::vector<float>(4 * std::size_t(w) * std::size_t(h), 0.0f)}; }

// An image covering just tile `t` (see Image::x0).
Image blank_tile(const Tile& t) {
  Image image = blank(t.x1 - t.x0, t.y1 - t.y0);
  image.x0 = t.x0;
  image.y0 = t.y0;
  return image;
}

MPI_Status probe_politely(int source, int tag) {
  MPI_Status status;
  format::probe_politely(source, tag, MPI_COMM_WORLD, status);
  return status;
}

// The schedule over the view's tile grid (make_tiles clamps the counts to the image size).
TileSchedule make_schedule(const Job& job, int renderers, bool fixed) {
  return TileSchedule(std::clamp(job.render.tiles_x, 1, std::max(job.width, 1)),
                      std::clamp(job.render.tiles_y, 1, std::max(job.height, 1)), renderers, fixed);
}

View view_of(const Job& job, int view) { return View(job.cameras[static_cast<std::size_t>(view)], job.width, job.height); }

void write_outputs(const Job& job, int view, const Image& image) {
  const int n = job.opt.views;
  if (!job.opt.output.empty()) write_png(image, view_name(job.opt.output, view, n), job.background, job.opt.alpha);
  if (!job.opt.float_output.empty()) write_pfm(image, view_name(job.opt.float_output, view, n), job.background);
}

// Every view's tiles, handed out view after view: a renderer with nothing left in view v takes
// tiles of v + 1 while the others finish v, so no renderer waits at the end of a view.
class ViewSchedule {
 public:
  ViewSchedule(const Job& job, int renderers) : current_(static_cast<std::size_t>(renderers), 0) {
    for (int v = 0; v < job.opt.views; ++v) views_.push_back(make_schedule(job, renderers, job.static_schedule));
  }
  // The next {view, tile} for a renderer, or {-1, -1} when no view has a tile left for it.
  std::array<int, 2> next(int renderer) {
    int& v = current_[static_cast<std::size_t>(renderer)];
    for (; v < static_cast<int>(views_.size()); ++v) {
      const int tile = views_[static_cast<std::size_t>(v)].next(renderer);
      if (tile >= 0) return {v, tile};
    }
    return {-1, -1};
  }

 private:
  std::vector<TileSchedule> views_;
  std::vector<int> current_;
};

// Host side: hands out tiles to the workers that ask and renders tiles itself on a second thread
// (`own`; it reads through its own serial reader, so only this thread calls MPI), collects the
// results, and releases the workers once no tile is left. A view is written as soon as all its
// tiles are in, by the host's renderer between two of its tiles (the workers go on meanwhile);
// views still open when the host's renderer runs out of tiles are written at the end.
void host_all(const Job& job, int ranks, TileRenderer& own, std::vector<TileRecord>& records, double& busy,
              double& write_seconds) {
  const std::vector<Tile> tiles = make_tiles(job.width, job.height, job.render.tiles_x, job.render.tiles_y);
  const auto views = static_cast<std::size_t>(job.opt.views);
  ViewSchedule schedule(job, ranks);
  std::mutex lock;
  std::vector<std::optional<Image>> images(views);  // allocated by a view's first tile, freed once written
  std::vector<std::size_t> tiles_left(views, tiles.size());
  std::size_t next_to_write = 0;
  const auto image_of = [&](int view) -> Image& {  // under the lock
    std::optional<Image>& slot = images[static_cast<std::size_t>(view)];
    if (!slot) slot = blank(job.width, job.height);
    return *slot;
  };
  const auto write_finished = [&] {  // in view order, outside the lock
    for (;;) {
      Image image;
      std::size_t v = 0;
      {
        const std::lock_guard<std::mutex> hold(lock);
        if (next_to_write >= views || tiles_left[next_to_write] > 0) return;
        v = next_to_write++;
        image = std::move(*images[v]);
        images[v].reset();
      }
      const auto start = Clock::now();
      write_outputs(job, static_cast<int>(v), image);
      write_seconds += seconds_since(start);
    }
  };
  std::exception_ptr failure;
  std::thread host_renderer([&] {
    try {
      int current = -1;
      for (;;) {
        write_finished();
        std::array<int, 2> next{};
        Image* image = nullptr;
        {
          const std::lock_guard<std::mutex> hold(lock);
          next = schedule.next(0);
          if (next[0] < 0) return;
          image = &image_of(next[0]);
        }
        if (next[0] != current) own.set_view(view_of(job, next[0]));
        current = next[0];
        const auto start = Clock::now();
        TileRecord r;
        r.view = next[0];
        r.tile = next[1];
        r.box = own.tile(static_cast<std::size_t>(next[1]));
        own.render(static_cast<std::size_t>(next[1]), *image, r.stats);  // its own pixels only: no lock
        r.seconds = seconds_since(start);
        busy += r.seconds;
        const std::lock_guard<std::mutex> hold(lock);
        records.push_back(r);
        --tiles_left[static_cast<std::size_t>(next[0])];
      }
    } catch (...) {
      failure = std::current_exception();
    }
  });
  // A worker sends kTilesAhead + 1 requests at start and one with each result, so it is done once
  // its requests number its tiles plus kTilesAhead + 1 (every tile's result is in).
  std::vector<std::int64_t> requests(static_cast<std::size_t>(ranks), 0), assigned(requests);
  int finished = 0;
  std::vector<double> message;
  while (finished < ranks - 1) {
    const MPI_Status status = probe_politely(MPI_ANY_SOURCE, kTagRequest);
    const auto worker = static_cast<std::size_t>(status.MPI_SOURCE);
    ++requests[worker];
    int count = 0;
    MPI_Get_count(&status, MPI_DOUBLE, &count);
    message.resize(static_cast<std::size_t>(count));
    MPI_Recv(message.data(), count, MPI_DOUBLE, status.MPI_SOURCE, kTagRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    std::array<int, 2> assign{};
    {
      const std::lock_guard<std::mutex> hold(lock);
      if (count >= kHeader) {
        TileRecord r = unpack_stats(message.data(), status.MPI_SOURCE, tiles);
        copy_tile(r.box, message.data() + kHeader, image_of(r.view));
        records.push_back(r);
        --tiles_left[static_cast<std::size_t>(r.view)];
      }
      assign = schedule.next(status.MPI_SOURCE);
    }
    if (assign[0] >= 0) ++assigned[worker];
    MPI_Send(assign.data(), 2, MPI_INT, status.MPI_SOURCE, kTagAssign, MPI_COMM_WORLD);
    if (requests[worker] == assigned[worker] + kTilesAhead + 1) ++finished;
  }
  host_renderer.join();
  if (failure) std::rethrow_exception(failure);
  write_finished();
}

// --test-worker-fault: worker rank 1 dies (SIGKILL, as a crash or the OOM killer would do it) or
// throws after rendering its first tile, while the other workers still have tiles to render.
void inject_fault_for_tests(const Options& opt, int tiles_done) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (opt.test_fault.empty() || rank != 1 || tiles_done != 1) return;
  if (opt.test_fault == "kill") std::raise(SIGKILL);
  throw RenderError("worker rank 1: injected fault (--test-worker-fault)");
}

// Worker side: ask, render, send back, until told {-1, -1}. It keeps kTilesAhead requests
// ahead of the tile it renders, so the next assignment is waiting when a tile is done (the host
// answers within its polling interval, up to 0.5 ms). The renderer lives across views: meta-cells
// it keeps are not read again.
void worker_all(const Job& job, TileRenderer& renderer, double& busy, int& tiles_done) {
  for (int k = 0; k <= kTilesAhead; ++k) MPI_Send(nullptr, 0, MPI_DOUBLE, 0, kTagRequest, MPI_COMM_WORLD);
  int pending = kTilesAhead + 1;  // requests not answered yet
  int current = -1;
  std::vector<double> message;
  for (;;) {
    std::array<int, 2> assign{};
    MPI_Recv(assign.data(), 2, MPI_INT, 0, kTagAssign, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    --pending;
    const auto [view, tile] = assign;
    if (view < 0) {  // no tile left: the other answers say so too
      for (; pending > 0; --pending) MPI_Recv(assign.data(), 2, MPI_INT, 0, kTagAssign, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      return;
    }
    if (view != current) renderer.set_view(view_of(job, view));
    current = view;
    const auto start = Clock::now();
    TileStats stats;
    Image scratch = blank_tile(renderer.tile(static_cast<std::size_t>(tile)));
    renderer.render(static_cast<std::size_t>(tile), scratch, stats);
    const double seconds = seconds_since(start);
    busy += seconds;
    ++tiles_done;
    inject_fault_for_tests(job.opt, tiles_done);
    message = pack_stats(view, tile, stats, seconds);
    message.insert(message.end(), scratch.rgba.begin(), scratch.rgba.end());
    MPI_Send(message.data(), int(message.size()), MPI_DOUBLE, 0, kTagRequest, MPI_COMM_WORLD);
    ++pending;
  }
}

// The reference image of one view (rank 0 alone).
Image reference_view(const Job& job, int view, format::ContainerReader& reader) {
  return render_reference(reader, job.field, job.tf, view_of(job, view));
}

void write_stats(const Job& job, const std::vector<TileRecord>& records, const nlohmann::json& workers,
                 const nlohmann::json& phases, int ranks) {
  nlohmann::json j;
  j["input"] = job.opt.input;
  j["ranks"] = ranks;
  j["size"] = {job.width, job.height};
  j["tiles"] = {job.render.tiles_x, job.render.tiles_y};
  j["views"] = job.opt.views;
  j["algorithm"] = job.opt.reference ? "reference ray caster"
                   : job.render.face_sweep ? "meta-cell sweep, ZSweep face crossings"
                                           : "meta-cell sweep, per-tet ray clipping";
  j["kernel"] = job.opt.reference ? "exact" : kernel_name(job.render.kernel);
  if (!job.opt.reference && job.render.kernel == IntegrationKernel::preintegrated)
    j["preint_size"] = job.render.preint_size;
  j["schedule"] = ranks >= 2 && !job.opt.reference ? job.opt.schedule : "serial";
  j["opacity_cutoff"] = job.render.opacity_cutoff;
  j["opacity_scale"] = job.opt.opacity_scale;
  j["skip_invisible"] = job.render.skip_invisible;
  j["phases_seconds"] = phases;
  TileStats total;
  nlohmann::json tiles = nlohmann::json::array();
  for (const auto& r : records) {
    total.add(r.stats);
    tiles.push_back({{"view", r.view}, {"tile", r.tile}, {"worker", r.worker},
                     {"box", {r.box.x0, r.box.y0, r.box.x1, r.box.y1}},
                     {"metacells_overlapping", r.stats.metacells_overlapping},
                     {"metacells_invisible", r.stats.metacells_invisible},
                     {"metacells_read", r.stats.metacells_read}, {"metacells_loaded", r.stats.metacells_loaded},
                     {"bytes_read", r.stats.bytes_read}, {"metacells_restored", r.stats.metacells_restored},
                     {"bytes_restored", r.stats.bytes_restored},
                     {"fragments", r.stats.fragments}, {"compositing_passes", r.stats.compositing_passes},
                     {"seconds", r.seconds}, {"seconds_read", r.stats.seconds_read},
                     {"seconds_project", r.stats.seconds_project}, {"seconds_composite", r.stats.seconds_composite}});
  }
  j["totals"] = {{"metacells_read", total.metacells_read}, {"metacells_loaded", total.metacells_loaded},
                 {"metacells_invisible", total.metacells_invisible},
                 {"bytes_read", total.bytes_read}, {"metacells_restored", total.metacells_restored},
                 {"bytes_restored", total.bytes_restored}, {"fragments", total.fragments},
                 {"compositing_passes", total.compositing_passes}, {"seconds_read", total.seconds_read},
                 {"seconds_project", total.seconds_project}, {"seconds_composite", total.seconds_composite}};
  j["per_tile"] = tiles;
  j["workers"] = workers;
  const std::filesystem::path out = job.opt.stats_output, tmp = out.string() + ".partial";
  {
    std::ofstream f(tmp);
    f << j.dump(2) << "\n";
    f.close();
    if (!f) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw RenderError(out.string() + ": cannot write the statistics");
    }
  }
  std::filesystem::rename(tmp, out);
}

void add_options(CLI::App& app, Options& o) {
  app.add_option("FILE", o.input, "metacell container (.hdf)")->required();
  app.add_option("-o,--output", o.output, "output PNG (views > 1: NAME_k.png)");
  app.add_option("--field", o.field, "point field to render (default: the first)");
  app.add_option("--tf", o.tf, "ParaView preset .json or a built-in: grayscale-ramp, cool-warm-ramp, constant");
  app.add_option("--size", o.size, "image size WxH (default 512x512)");
  app.add_option("--azimuth", o.azimuth, "degrees about the view up");
  app.add_option("--elevation", o.elevation, "degrees up");
  app.add_option("--zoom", o.zoom, "magnification (> 1 moves closer)");
  app.add_option("--camera", o.camera_file, "camera JSON {position, focal_point, view_up, view_angle, orthographic, parallel_scale}");
  app.add_flag("--ortho", o.ortho, "orthographic projection");
  app.add_option("--tiles", o.tiles,
                 "tiles WxH, or auto (default: tiles of about 64x64 pixels, 8x8 at 512x512; a tile visits only the "
                 "faces that reach it, and its pixel lists take memory; 1x1 holds lists for the whole image)");
  app.add_option("--cache-mb", o.cache_mb,
                 "per worker, keep read meta-cells (faces, per-view projection) up to this many MiB (default 80: a B2 renderer stays under 256 MB over six views)")
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--scratch-mb", o.scratch_mb,
                 "per worker, keep meta-cells the cache evicts, built, in an unlinked scratch file of at most this "
                 "many MiB and read them back from there (default 4096; 0 = read and build them again)")
      ->check(CLI::Range(0, 1 << 30));
  app.add_option("--scratch-dir", o.scratch_dir, "directory of the scratch file (default: TMPDIR or /tmp)");
  app.add_option("--views", o.views, "render K views, 60 degrees apart in azimuth");
  app.add_option("--background", o.background, "R,G,B in 0..1 (or 0..255)");
  app.add_option("--float", o.float_output, "also write linear RGB floats (PFM)");
  app.add_option("--stats", o.stats_output, "write statistics JSON");
  app.add_option("--opacity-cutoff", o.cutoff, "stop a pixel at this opacity (default 0.999; 1 = never)");
  app.add_option("--opacity-scale", o.opacity_scale,
                 "multiply the transfer function's attenuation (per unit world length) by this factor (default 1)");
  app.add_flag("--read-invisible", o.read_invisible,
               "also read meta-cells whose scalar interval maps to zero opacity (they add nothing; for checks)");
  app.add_flag("--alpha", o.alpha, "write RGBA PNG (unpremultiplied) instead of RGB over the background");
  app.add_flag("--reference", o.reference, "slow reference ray caster (rank 0 only)");
  app.add_flag("--tet-clip", o.tet_clip, "clip rays against whole tets instead of ZSweep's face crossings");
  app.add_option("--kernel", o.kernel,
                 "segment integral: exact (default), midpoint (homogeneous at the midpoint scalar) or preintegrated "
                 "(a --preint-size squared table; the reference always uses exact)")
      ->check(CLI::IsMember({"exact", "midpoint", "preintegrated"}));
  app.add_option("--preint-size", o.preint_size, "pre-integration table samples per scalar axis (default 256)")
      ->check(CLI::Range(2, PreintegrationTable::kMaxSize));
  app.add_option("--schedule", o.schedule,
                 "tiles to renderers (the host and the workers): dynamic (default, self-scheduling: the next tile "
                 "of its Hilbert run to whoever asks) or static (round-robin: tile k to renderer k mod N, 0 = host)")
      ->check(CLI::IsMember({"dynamic", "static"}));
  app.add_flag("--force", o.force, "replace existing outputs");
  app.add_option("--test-worker-fault", o.test_fault, "tests only")->group("")->check(CLI::IsMember({"kill", "throw"}));
}

int render_all(const Job& job, int rank, int ranks, std::vector<TileRecord>& records, nlohmann::json& workers,
               nlohmann::json& phases) {
  const bool parallel = ranks >= 2 && !job.opt.reference;
  MPI_Comm worker_comm = MPI_COMM_NULL;
  if (parallel) MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : 1, rank, &worker_comm);
  auto start = Clock::now();
  format::OpenOptions open;
  if (parallel && rank != 0) open = {format::IoMode::independent, worker_comm};
  // The host renders too, reading serially on its own thread (see host_all).
  std::optional<format::ContainerReader> reader;
  reader.emplace(job.opt.input, open);
  std::optional<TileRenderer> renderer;
  renderer.emplace(*reader, job.field, job.tf, job.render);
  phases["open"] = seconds_since(start);
  double busy = 0;
  int tiles_done = 0;
  double render_seconds = 0, write_seconds = 0;
  if (job.opt.reference) {
    for (int v = 0; v < job.opt.views && rank == 0; ++v) {
      start = Clock::now();
      const Image image = reference_view(job, v, *reader);
      render_seconds += seconds_since(start);
      start = Clock::now();
      write_outputs(job, v, image);
      write_seconds += seconds_since(start);
    }
  } else if (rank == 0) {  // with one rank, the host renders every tile itself
    start = Clock::now();
    host_all(job, parallel ? ranks : 1, *renderer, records, busy, write_seconds);
    render_seconds = seconds_since(start) - write_seconds;  // writing overlapped the workers' tiles
  } else {
    worker_all(job, *renderer, busy, tiles_done);
  }
  phases["render"] = render_seconds;
  phases["write"] = write_seconds;
  if (parallel) {
    double summary[3] = {busy, double(tiles_done), static_cast<double>(format::peak_rss_bytes())};
    if (rank == 0) {
      int own_tiles = 0;
      for (const auto& r : records) own_tiles += r.worker == 0 ? 1 : 0;
      workers.push_back({{"rank", 0}, {"busy_seconds", busy}, {"tiles", own_tiles},
                         {"peak_rss_bytes", std::int64_t(summary[2])}});
      for (int w = 1; w < ranks; ++w) {
        MPI_Recv(summary, 3, MPI_DOUBLE, w, kTagWorkerSummary, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        workers.push_back({{"rank", w}, {"busy_seconds", summary[0]}, {"tiles", int(summary[1])},
                           {"peak_rss_bytes", std::int64_t(summary[2])}});
      }
    } else {
      MPI_Send(summary, 3, MPI_DOUBLE, 0, kTagWorkerSummary, MPI_COMM_WORLD);
    }
    renderer.reset();
    reader.reset();
    MPI_Comm_free(&worker_comm);
  } else if (rank == 0) {
    double seconds = 0;
    for (const auto& r : records) seconds += r.seconds;
    workers.push_back({{"rank", 0}, {"busy_seconds", seconds}, {"tiles", int(records.size())},
                       {"peak_rss_bytes", format::peak_rss_bytes()}});
  }
  return 0;
}

}  // namespace

int run_driver(int argc, char** argv) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  CLI::App app{"metacell-render: out-of-core volume rendering of a metacell container (MPI)"};
  Options opt;
  add_options(app, opt);
  std::ostringstream quiet;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return rank == 0 ? app.exit(e) : app.exit(e, quiet, quiet);
  }
  if (opt.output.empty() && opt.float_output.empty()) {
    if (rank == 0) std::cerr << "metacell-render: give an output with -o OUT.png and/or --float OUT.pfm\n";
    return kExitBadInput;
  }
  // Every rank validates identically, so all agree on failing before any message is exchanged.
  Job job;
  try {
    format::register_zstd_filter();
    const format::ContainerReader probe(opt.input);
    job = prepare_job(opt, probe);
  } catch (const std::filesystem::filesystem_error& e) {
    if (rank == 0) std::cerr << "metacell-render: " << e.path1().string() << ": output exists; use --force to replace it\n";
    return kExitOutputExists;
  } catch (const std::exception& e) {
    if (rank == 0) std::cerr << "metacell-render: " << e.what() << "\n";
    return kExitBadInput;
  }
  try {
    std::vector<TileRecord> records;
    nlohmann::json workers = nlohmann::json::array(), phases;
    const auto start = Clock::now();
    render_all(job, rank, ranks, records, workers, phases);
    phases["total"] = seconds_since(start);
    if (rank == 0 && !opt.stats_output.empty()) write_stats(job, records, workers, phases, ranks);
  } catch (const std::exception& e) {
    std::cerr << "metacell-render (rank " << rank << "): " << e.what() << std::endl;
    // Other ranks may wait for this one forever. Leaving without MPI_Finalize makes mpirun end the
    // job (as for a killed rank); MPI_Abort's path through mpirun crashed or hung it now and then
    // (Open MPI 4.1: PMIx_server_finalize, show_help unpacking).
    if (ranks > 1) std::_Exit(kExitError);
    return kExitError;
  }
  return 0;
}

}  // namespace metacell::render
