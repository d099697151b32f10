// PNG and OpenEXR files of the conventions (docs/conventions.md) through OpenImageIO.
// Every writer goes through write_atomically, so a failed write never leaves a partial file
// and never destroys the one already there.
#include "vkadf/image.h"

#include <cmath>
#include <cstddef>
#include <limits>

#include <OpenImageIO/imageio.h>

#include "util/atomic_file.h"

namespace vkadf {

namespace {

static_assert(sizeof(glm::vec3) == 3 * sizeof(float), "normals are written as packed floats");

// Far beyond any render (16k x 16k) but small enough that no plane size overflows and that
// a corrupt header cannot ask for terabytes.
constexpr std::size_t kMaxPixels = std::size_t(1) << 28;

Result<void> check_size(const std::string& path, int width, int height) {
    if (width <= 0 || height <= 0)
        return Error{"cannot write '" + path + "': image size " + std::to_string(width) + "x" + std::to_string(height) +
                     " is empty"};
    if (std::size_t(width) * std::size_t(height) > kMaxPixels)
        return Error{"cannot write '" + path + "': image size " + std::to_string(width) + "x" + std::to_string(height) +
                     " is too large"};
    return success();
}

Result<void> check_plane(const std::string& path, const char* plane, std::size_t have, std::size_t want) {
    if (have == want) return success();
    if (have == 0) return Error{"cannot write '" + path + "': the frame has no " + plane + " plane"};
    return Error{"cannot write '" + path + "': the " + plane + " plane has " + std::to_string(have) +
                 " elements, the image size needs " + std::to_string(want)};
}

// Writes one image in the format named by `format` ("png", "openexr") regardless of the
// extension of the temporary name.
Result<void> write_image(const std::string& path, const char* format, const OIIO::ImageSpec& spec, OIIO::TypeDesc type,
                         const void* pixels) {
    return write_atomically(path, [&](const std::string& temp) -> Result<void> {
        auto out = OIIO::ImageOutput::create(format);
        if (!out)
            return Error{"cannot write '" + path + "': OpenImageIO has no " + format + " writer (" + OIIO::geterror() +
                         ")"};
        if (!out->open(temp, spec)) return Error{"cannot write '" + path + "': " + out->geterror(), ErrorKind::io};
        const bool written = out->write_image(type, pixels);
        const std::string write_error = written ? std::string() : out->geterror();
        const bool closed = out->close();
        if (!written) return Error{"cannot write '" + path + "': " + write_error, ErrorKind::io};
        if (!closed) return Error{"cannot write '" + path + "': " + out->geterror(), ErrorKind::io};
        return success();
    });
}

// Opens any image OpenImageIO reads; the error carries its reason.
Result<std::unique_ptr<OIIO::ImageInput>> open_image(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        std::string reason = OIIO::geterror();
        if (reason.empty()) reason = "cannot open the file";
        return Error{"cannot read '" + path + "': " + reason, ErrorKind::io};
    }
    return in;
}

// Reads the whole image as `type` into data, closes it, and says why where the read failed.
Result<void> read_and_close(const std::string& path, OIIO::ImageInput& in, int channels, OIIO::TypeDesc type,
                            void* data) {
    const bool ok = in.read_image(0, 0, 0, channels, type, data);
    const std::string reason = ok ? std::string() : in.geterror();
    in.close();
    if (!ok) return Error{"cannot read '" + path + "': " + reason, ErrorKind::io};
    return success();
}

// Opens an EXR and checks that it holds exactly `names`, in order, as a flat image.
Result<std::unique_ptr<OIIO::ImageInput>> open_exr(const std::string& path, const std::vector<std::string>& names,
                                                   const char* what) {
    auto opened = open_image(path);
    if (!opened) return opened.error();
    std::unique_ptr<OIIO::ImageInput> in = std::move(opened).value();
    const OIIO::ImageSpec& spec = in->spec();
    const auto join = [](const std::vector<std::string>& list) {
        std::string s;
        for (const auto& n : list) s += (s.empty() ? "" : ",") + n;
        return s;
    };
    if (spec.channelnames != names)
        return Error{"'" + path + "' is not a " + what + " image: it has channels " + join(spec.channelnames) +
                     ", expected exactly " + join(names) + " (docs/conventions.md)"};
    if (spec.deep) return Error{"'" + path + "' is a deep image; expected a flat " + what + " image"};
    if (spec.depth > 1) return Error{"'" + path + "' is a volume; expected a 2D " + what + " image"};
    if (spec.width <= 0 || spec.height <= 0 || std::size_t(spec.width) * std::size_t(spec.height) > kMaxPixels)
        return Error{"'" + path + "' has an unsupported size " + std::to_string(spec.width) + "x" +
                     std::to_string(spec.height)};
    return in;
}

Result<void> read_pixels(const std::string& path, OIIO::ImageInput& in, void* data) {
    return read_and_close(path, in, in.spec().nchannels, OIIO::TypeDesc::FLOAT, data);
}

OIIO::ImageSpec exr_spec(int width, int height, const std::vector<std::string>& names) {
    OIIO::ImageSpec spec(width, height, int(names.size()), OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    spec.alpha_channel = -1;
    spec.z_channel = names.size() == 1 ? 0 : -1;
    spec.attribute("compression", "zip");  // lossless: the files are compared bit for bit
    return spec;
}

}  // namespace

Result<void> write_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgba) {
    if (auto s = check_size(path, width, height); !s) return s;
    if (auto s = check_plane(path, "colour", rgba.size(), 4 * std::size_t(width) * height); !s) return s;
    OIIO::ImageSpec spec(width, height, 4, OIIO::TypeDesc::UINT8);
    spec.alpha_channel = 3;
    // Our alpha is straight; without this OpenImageIO treats the buffer as premultiplied.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    return write_image(path, "png", spec, OIIO::TypeDesc::UINT8, rgba.data());
}

Result<void> write_depth_exr(const std::string& path, const Frame& frame) {
    if (auto s = check_size(path, frame.width, frame.height); !s) return s;
    const std::size_t pixels = std::size_t(frame.width) * frame.height;
    if (auto s = check_plane(path, "depth", frame.depth.size(), pixels); !s) return s;
    return write_image(path, "openexr", exr_spec(frame.width, frame.height, {"Z"}), OIIO::TypeDesc::FLOAT,
                       frame.depth.data());
}

Result<void> write_normal_exr(const std::string& path, const Frame& frame) {
    if (auto s = check_size(path, frame.width, frame.height); !s) return s;
    const std::size_t pixels = std::size_t(frame.width) * frame.height;
    if (auto s = check_plane(path, "normal", frame.normal.size(), pixels); !s) return s;
    return write_image(path, "openexr", exr_spec(frame.width, frame.height, {"R", "G", "B"}), OIIO::TypeDesc::FLOAT,
                       frame.normal.data());
}

Result<Frame> read_depth_exr(const std::string& path) {
    auto in = open_exr(path, {"Z"}, "depth");
    if (!in) return in.error();
    Frame frame;
    frame.width = (*in)->spec().width;
    frame.height = (*in)->spec().height;
    frame.depth.resize(std::size_t(frame.width) * frame.height);
    if (auto s = read_pixels(path, **in, frame.depth.data()); !s) return s.error();
    return frame;
}

Result<Frame> read_normal_exr(const std::string& path) {
    auto in = open_exr(path, {"R", "G", "B"}, "normal");
    if (!in) return in.error();
    Frame frame;
    frame.width = (*in)->spec().width;
    frame.height = (*in)->spec().height;
    frame.normal.resize(std::size_t(frame.width) * frame.height);
    if (auto s = read_pixels(path, **in, frame.normal.data()); !s) return s.error();
    return frame;
}

Result<std::vector<float>> read_factor_image(const std::string& path, int& width, int& height) {
    auto opened = open_image(path);
    if (!opened) return opened.error();
    std::unique_ptr<OIIO::ImageInput> in = std::move(opened).value();
    const OIIO::ImageSpec& spec = in->spec();
    const bool png = std::string(in->format_name()) == "png";
    if (!png && !(std::string(in->format_name()) == "openexr" && spec.nchannels == 1))
        return Error{"'" + path + "' is not a factor image: expected a PNG or a one-channel OpenEXR"};
    if (spec.deep || spec.depth > 1 || spec.width <= 0 || spec.height <= 0 ||
        std::size_t(spec.width) * std::size_t(spec.height) > kMaxPixels)
        return Error{"'" + path + "' is not a flat image of a supported size"};
    width = spec.width;
    height = spec.height;
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    std::vector<float> values(pixels);
    if (png) {  // the bytes as they are: a float read would apply no curve either, but round
        std::vector<std::uint8_t> bytes(pixels);
        if (auto s = read_and_close(path, *in, 1, OIIO::TypeDesc::UINT8, bytes.data()); !s) return s.error();
        for (std::size_t p = 0; p < pixels; ++p) values[p] = float(bytes[p]) / 255.0f;
    } else if (auto s = read_and_close(path, *in, 1, OIIO::TypeDesc::FLOAT, values.data()); !s) {
        return s.error();
    }
    return values;
}

}  // namespace vkadf
