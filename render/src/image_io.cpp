// image_io.cpp — PNG (libpng's simplified API) and PFM images, written atomically; comparison.
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

std::filesystem::path temporary_name(const std::filesystem::path& file) {
  return file.string() + ".partial-" + std::to_string(::getpid());
}

// Writes under a temporary name beside the file and renames it into place on commit(). Any
// failure (a full disk) removes the temporary file and names the file and the system's reason.
class AtomicWriter {
 public:
  explicit AtomicWriter(std::filesystem::path file) : file_(std::move(file)), tmp_(temporary_name(file_)) {
    out_.reset(std::fopen(tmp_.c_str(), "wb"));
    if (!out_) fail("cannot create " + tmp_.filename().string());
  }
  ~AtomicWriter() {
    if (committed_) return;
    out_.reset();
    std::error_code ignored;
    std::filesystem::remove(tmp_, ignored);
  }
  AtomicWriter(const AtomicWriter&) = delete;
  AtomicWriter& operator=(const AtomicWriter&) = delete;

  std::FILE* stream() { return out_.get(); }
  void write(const void* data, std::size_t bytes) {
    if (std::fwrite(data, 1, bytes, out_.get()) != bytes) fail("cannot write");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw RenderError(file_.string() + ": " + what + ": " + std::strerror(errno != 0 ? errno : EIO));
  }
  void commit() {
    if (std::fflush(out_.get()) != 0 || std::ferror(out_.get())) fail("cannot write");
    if (std::fclose(out_.release()) != 0) fail("cannot write");
    std::error_code ec;
    std::filesystem::rename(tmp_, file_, ec);
    if (ec) throw RenderError(file_.string() + ": cannot write: " + ec.message());
    committed_ = true;
  }

 private:
  struct Closer {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::filesystem::path file_, tmp_;
  std::unique_ptr<std::FILE, Closer> out_;
  bool committed_ = false;
};

// The pixel over the background, RGB.
Vec3 over(const float* px, const Vec3& bg) {
  const double t = 1 - static_cast<double>(px[3]);
  return {px[0] + t * bg[0], px[1] + t * bg[1], px[2] + t * bg[2]};
}

png_byte to_byte(double v) { return static_cast<png_byte>(std::lround(std::clamp(v, 0.0, 1.0) * 255)); }

void check_size(const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != 4 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw RenderError("image: size does not match its pixels");
}

Image read_png(const std::filesystem::path& file) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, file.c_str()))
    throw RenderError(file.string() + ": not a readable PNG: " + png.message);
  png.format = PNG_FORMAT_RGBA;
  std::vector<png_byte> bytes(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, bytes.data(), 0, nullptr)) {
    png_image_free(&png);
    throw RenderError(file.string() + ": cannot decode PNG: " + png.message);
  }
  Image image{static_cast<int>(png.width), static_cast<int>(png.height), {}};
  image.rgba.resize(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) image.rgba[i] = static_cast<float>(bytes[i]) / 255.0f;
  return image;
}

Image read_pfm(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RenderError(file.string() + ": cannot open");
  std::string magic;
  long long w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  in.get();  // the single whitespace after the header
  const int channels = magic == "PF" ? 3 : magic == "Pf" ? 1 : 0;
  if (!in || channels == 0) throw RenderError(file.string() + ": byte 0: not a PFM header (PF/Pf W H scale)");
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536)
    throw RenderError(file.string() + ": header: implausible PFM size " + std::to_string(w) + "x" + std::to_string(h));
  const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(channels);
  std::vector<float> data(n);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(n * sizeof(float)));
  if (static_cast<std::size_t>(in.gcount()) != n * sizeof(float))
    throw RenderError(file.string() + ": byte " + std::to_string(in.tellg()) + ": PFM pixel data is truncated");
  const bool big_endian_file = scale > 0;
  if (big_endian_file)
    for (float& f : data) {
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      u = __builtin_bswap32(u);
      std::memcpy(&f, &u, 4);
    }
  Image image{static_cast<int>(w), static_cast<int>(h), std::vector<float>(4 * static_cast<std::size_t>(w * h), 1.0f)};
  for (long long y = 0; y < h; ++y)
    for (long long x = 0; x < w; ++x) {
      const std::size_t src = static_cast<std::size_t>(((h - 1 - y) * w + x) * channels);  // PFM rows go bottom up
      const std::size_t dst = static_cast<std::size_t>(4 * (y * w + x));
      for (int c = 0; c < 3; ++c) image.rgba[dst + static_cast<std::size_t>(c)] = data[src + static_cast<std::size_t>(channels == 3 ? c : 0)];
    }
  return image;
}

}  // namespace

void write_png(const Image& image, const std::filesystem::path& file, const Vec3& background, bool with_alpha) {
  check_size(image);
  const int channels = with_alpha ? 4 : 3;
  std::vector<png_byte> bytes(static_cast<std::size_t>(channels) * image.rgba.size() / 4);
  for (std::size_t i = 0; i < image.rgba.size() / 4; ++i) {
    const float* px = &image.rgba[4 * i];
    png_byte* out = &bytes[static_cast<std::size_t>(channels) * i];
    if (with_alpha) {
      const double a = px[3];
      for (int c = 0; c < 3; ++c) out[c] = to_byte(a > 0 ? px[c] / a : 0);
      out[3] = to_byte(a);
    } else {
      const Vec3 rgb = over(px, background);
      for (int c = 0; c < 3; ++c) out[c] = to_byte(rgb[c]);
    }
  }
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = with_alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
#ifdef PNG_IMAGE_FLAG_FAST
  png.flags |= PNG_IMAGE_FLAG_FAST;  // zlib's fast setting: a 512x512 view in ~5 ms instead of ~25
#endif
  AtomicWriter out(file);
  errno = 0;
  if (!png_image_write_to_stdio(&png, out.stream(), 0, bytes.data(), 0, nullptr))
    out.fail(std::string("cannot write PNG (") + png.message + ")");
  out.commit();
}

void write_pfm(const Image& image, const std::filesystem::path& file, const Vec3& background) {
  check_size(image);
  AtomicWriter out(file);
  const std::string header = "PF\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n-1.0\n";
  out.write(header.data(), header.size());  // negative scale: little endian
  std::vector<float> row(3 * static_cast<std::size_t>(image.width));
  for (int y = image.height - 1; y >= 0; --y) {
    for (int x = 0; x < image.width; ++x) {
      const Vec3 rgb = over(&image.rgba[4 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width) + static_cast<std::size_t>(x))], background);
      for (int c = 0; c < 3; ++c) row[3 * static_cast<std::size_t>(x) + static_cast<std::size_t>(c)] = static_cast<float>(rgb[c]);
    }
    out.write(row.data(), row.size() * sizeof(float));
  }
  out.commit();
}

Image read_image(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RenderError(file.string() + ": cannot open");
  char magic[2] = {0, 0};
  in.read(magic, 2);
  if (magic[0] == 'P' && (magic[1] == 'F' || magic[1] == 'f')) return read_pfm(file);
  return read_png(file);
}

ImageDifference compare_images(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw RenderError("images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + " vs " +
                      std::to_string(b.width) + "x" + std::to_string(b.height));
  check_size(a);
  check_size(b);
  ImageDifference d;
  Vec3 sq{0, 0, 0};
  const std::size_t n = a.rgba.size() / 4;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      const double e = std::abs(static_cast<double>(a.rgba[4 * i + c]) - static_cast<double>(b.rgba[4 * i + c]));
      sq[c] += e * e;
      d.max_abs[c] = std::max(d.max_abs[c], e);
    }
  for (int c = 0; c < 3; ++c) d.rmse[c] = std::sqrt(sq[c] / static_cast<double>(n));
  const double mse = (sq[0] + sq[1] + sq[2]) / (3.0 * static_cast<double>(n));
  d.rmse_all = std::sqrt(mse);
  d.psnr = mse > 0 ? 10 * std::log10(1 / mse) : std::numeric_limits<double>::infinity();
  return d;
}

}  // namespace metacell::render
