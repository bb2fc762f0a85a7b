#include "kernel_sources.h"

#include <map>
#include <set>
#include <sstream>

#include "error.h"

namespace mlt {

const std::string& kernel_file(const std::string& path) {
    static const std::map<std::string, std::string> files = [] {
        std::map<std::string, std::string> m;
        for (int i = 0; i < kNumKernelFiles; ++i) m[kKernelFiles[i].path] = kKernelFiles[i].text;
        return m;
    }();
    auto it = files.find(path);
    if (it == files.end()) throw InputError("no embedded kernel file '" + path + "'");
    return it->second;
}

static std::string dir_of(const std::string& p) {
    auto s = p.rfind('/');
    return s == std::string::npos ? std::string() : p.substr(0, s + 1);
}

static void resolve(const std::string& path, std::set<std::string>& seen, std::ostringstream& out) {
    if (!seen.insert(path).second) return;
    std::istringstream in(kernel_file(path));
    std::string line;
    int n = 0;
    out << "#line 1 \"" << path << "\"\n";
    while (std::getline(in, line)) {
        ++n;
        auto pos = line.find("#include \"");
        if (pos != std::string::npos && line.find_first_not_of(" \t") == pos) {
            auto b = pos + 10, e = line.find('"', b);
            std::string inc = line.substr(b, e - b);
            std::string rel = dir_of(path) + inc;
            bool local = false;
            for (int i = 0; i < kNumKernelFiles; ++i) local |= rel == kKernelFiles[i].path;
            resolve(local ? rel : inc, seen, out);
            out << "#line " << n + 1 << " \"" << path << "\"\n";
            continue;
        }
        out << line << '\n';
    }
}

std::string resolve_kernel_source(const std::string& path) {
    std::set<std::string> seen;
    std::ostringstream out;
    resolve(path, seen, out);
    return out.str();
}

}  // namespace mlt
