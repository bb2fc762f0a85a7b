#include "provenance.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <ctime>
#include <fstream>

#include "error.h"
#include "render.h"
#include "settings.h"

namespace mlt {

std::string file_fnv1a64(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return "";
    uint64_t h = 1469598103934665603ull;  // FNV-1a (Fowler, Noll, Vo), 64-bit offset basis and prime
    char buf[1 << 16];
    while (f) {
        f.read(buf, sizeof buf);
        for (std::streamsize i = 0; i < f.gcount(); ++i) h = (h ^ (unsigned char)buf[i]) * 1099511628211ull;
    }
    char out[17];
    std::snprintf(out, sizeof out, "%016llx", (unsigned long long)h);
    return out;
}

std::string shell_join(const std::vector<std::string>& args) {
    std::string out;
    for (const std::string& a : args) {
        bool plain = !a.empty();
        for (char c : a)
            if (!(std::isalnum((unsigned char)c) || std::string("_./=,:+-").find(c) != std::string::npos)) plain = false;
        std::string q = "'";
        for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
        q += "'";
        out += (out.empty() ? "" : " ") + (plain ? a : q);
    }
    return out;
}

static std::string number(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.10g", x);
    return b;
}

Metadata run_record(const RenderSettings& st, const RenderStats& rs, int width, int height, const char* version) {
    char when[32];
    std::time_t now = std::time(nullptr);
    std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    std::string devices;
    for (const auto& d : rs.devices) devices += (devices.empty() ? "" : "; ") + d.name;
    char secs[32];
    std::snprintf(secs, sizeof secs, "%.3f", rs.seconds);
    return {{"mlt:version", version},
            {"mlt:command", "mlt render " + shell_join(st.args)},
            {"mlt:scene", st.args.empty() ? st.scene : st.args[0]},
            {"mlt:scene_fnv1a64", file_fnv1a64(st.scene)},
            {"mlt:resolution", std::to_string(width) + "x" + std::to_string(height)},
            {"mlt:integrator", st.integrator},
            {"mlt:seed", std::to_string(st.seed)},
            {"mlt:spp", st.spp > 0 ? std::to_string(st.spp) : std::string("none (a time, a target error or the default)")},
            {"mlt:time_limit", number(st.time_limit)},
            {"mlt:max_depth", std::to_string(st.max_depth)},
            {"mlt:devices", devices},
            {"mlt:seconds", secs},
            {"mlt:samples", std::to_string(rs.samples)},  // pixel samples (pt, bdpt) or mutations (chains)
            {"mlt:uniform_samples", std::to_string((unsigned long long)rs.uniform_samples)},
            {"mlt:interrupted", rs.interrupted ? "true" : "false"},
            {"mlt:date", when}};
}

std::string with_run_record(const std::string& json, const Metadata& record, const std::vector<std::string>& args) {
    nlohmann::ordered_json run;
    for (const auto& [k, v] : record) run[k.substr(4)] = v;  // without the "mlt:" prefix
    run["args"] = args;
    std::string s = json;
    const size_t close = s.find_last_of('}');
    if (close == std::string::npos) return json;
    std::string body = run.dump(2);
    // indent the object one level, as the stats around it
    std::string indented;
    for (char c : body) indented += c == '\n' ? std::string("\n  ") : std::string(1, c);
    return s.substr(0, close) + (s.find(':') != std::string::npos ? "," : "") + "\n  \"run\": " + indented + "\n}\n";
}

std::vector<std::string> args_from_stats(const std::string& path, std::string* scene_hash) {
    std::ifstream f(path);
    if (!f) throw InputError(path + ": cannot read the stats file");
    nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (j.is_discarded()) throw InputError(path + ": not a JSON file");
    if (!j.contains("run") || !j["run"].contains("args") || !j["run"]["args"].is_array())
        throw InputError(path + ": records no render arguments (\"run\": {\"args\": [...]}); written by an older mlt?");
    if (scene_hash && j["run"].contains("scene_fnv1a64") && j["run"]["scene_fnv1a64"].is_string())
        *scene_hash = j["run"]["scene_fnv1a64"].get<std::string>();
    std::vector<std::string> out;
    for (const auto& a : j["run"]["args"]) {
        if (!a.is_string()) throw InputError(path + ": \"run\".\"args\" holds a value that is not a string");
        out.push_back(a.get<std::string>());
    }
    return out;
}

}  // namespace mlt
