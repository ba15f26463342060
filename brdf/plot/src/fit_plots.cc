#include "gonio/plot/fit_plots.h"

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "gonio/common/png.h"

namespace gonio::plot {

Result<void> write_png(const cv::Mat& image, const std::string& path) {
  if (image.empty() || image.depth() != CV_8U)
    return make_error(ErrorCode::kInvalidArgument, "{}: not an 8-bit image", path);
  const int channels = image.channels();
  if (channels != 1 && channels != 3 && channels != 4)
    return make_error(ErrorCode::kInvalidArgument, "{}: {} channels (grey, BGR or BGRA)", path,
                      channels);
  // PNG's channel order is RGB(A), OpenCV's BGR(A).
  cv::Mat rgb;
  if (channels == 1)
    rgb = image;
  else
    cv::cvtColor(image, rgb, channels == 3 ? cv::COLOR_BGR2RGB : cv::COLOR_BGRA2RGBA);
  PngImage png;
  png.width = rgb.cols;
  png.height = rgb.rows;
  png.channels = channels;
  png.row = [&](int y) { return static_cast<const void*>(rgb.ptr<std::uint8_t>(y)); };
  auto bytes = encode_png(png);
  if (!bytes) return make_error(std::move(bytes.error()).with_context(path));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes->data()),
            static_cast<std::streamsize>(bytes->size()));
  out.close();
  if (!out) return make_error(ErrorCode::kIo, "{}: cannot write the PNG file", path);
  return {};
}

Result<std::vector<std::string>> write_fit_plots(const brdf::Model& model,
                                                 std::span<const double> params,
                                                 const brdf::FitData& data, const std::string& dir,
                                                 const FitPlotOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return make_error(ErrorCode::kIo, "plot folder {}: cannot create: {}", dir, ec.message());
  std::vector<std::string> written;
  auto slices = plot_slices(model, params, data, options.slices);
  if (!slices) return make_error(slices.error());
  const std::string slices_path = (std::filesystem::path(dir) / "slices.png").string();
  GONIO_TRY(write_png(slices->image, slices_path));
  written.push_back(slices_path);

  auto fitted = render_model_sphere(model, params, options.spheres);
  if (!fitted) return make_error(fitted.error());
  auto measured = render_sample_sphere(data, model.is_isotropic(params.data()), options.spheres);
  if (!measured) return make_error(measured.error());
  const SpherePlot spheres = compose_spheres(*fitted, *measured, model.name(), options.spheres);
  const std::string spheres_path = (std::filesystem::path(dir) / "spheres.png").string();
  GONIO_TRY(write_png(spheres.image, spheres_path));
  written.push_back(spheres_path);
  return written;
}

}  // namespace gonio::plot
