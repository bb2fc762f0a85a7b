// provenance.h: what a render's outputs record so that it can be run again
// (issue 26 item 4): the program version, the command line, the scene file and
// its hash, the resolution, integrator, seed, devices, time and samples. The
// stats JSON carries it as "run"; the image as text attributes ("mlt:..."),
// where the format has them (EXR header attributes, PNG tEXt chunks).
#pragma once
#include <string>
#include <vector>

#include "film.h"

namespace mlt {

struct RenderSettings;
struct RenderStats;

// 64-bit FNV-1a of a file's bytes, as 16 hex digits ("" when unreadable).
std::string file_fnv1a64(const std::string& path);

// The record of one render: `args` are its render arguments (the scene as an
// absolute path), `width` x `height` the camera's.
Metadata run_record(const RenderSettings& st, const RenderStats& rs, int width, int height, const char* version);

// `json` (RenderStats::json(), one object) with "run": the record, and "args" the arguments as a list.
std::string with_run_record(const std::string& json, const Metadata& record, const std::vector<std::string>& args);

// The render arguments a stats file recorded (its "run"."args"; *scene_hash,
// when given, gets "run"."scene_fnv1a64"). Throws InputError naming the file
// when it cannot be read or has none.
std::vector<std::string> args_from_stats(const std::string& path, std::string* scene_hash = nullptr);

// Arguments joined for a shell: each quoted where it holds anything but [A-Za-z0-9_./=,:+-].
std::string shell_join(const std::vector<std::string>& args);

}  // namespace mlt
