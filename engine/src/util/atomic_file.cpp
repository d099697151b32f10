#include "util/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <unistd.h>

namespace vkadf {

std::string temporary_path_for(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    const std::filesystem::path target(path);
    const std::string name = "." + target.stem().string() + ".tmp" + std::to_string(getpid()) +
                             "-" + std::to_string(counter++) + target.extension().string();
    return (target.parent_path() / name).string();
}

Status write_atomically(const std::string& path,
                        const std::function<Status(const std::string& temp_path)>& write) {
    if (path.empty()) return Error{"no output path given"};
    const std::string temp = temporary_path_for(path);
    Status written = write(temp);
    if (!written) {
        std::remove(temp.c_str());
        return written;
    }
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
        const std::string reason = std::strerror(errno);
        std::remove(temp.c_str());
        return Error{"cannot write '" + path + "': " + reason};
    }
    return success();
}

Status write_file_atomically(const std::string& path, const std::vector<std::uint8_t>& bytes) {
    return write_atomically(path, [&](const std::string& temp) -> Status {
        std::FILE* file = std::fopen(temp.c_str(), "wb");
        if (!file) return Error{"cannot write '" + path + "': " + std::strerror(errno)};
        const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
        const bool closed = std::fclose(file) == 0;
        if (!ok || !closed) return Error{"cannot write '" + path + "': disk full or I/O error"};
        return success();
    });
}

}  // namespace vkadf
