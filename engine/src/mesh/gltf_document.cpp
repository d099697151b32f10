// The glTF container and its JSON, up to tinygltf's Model: which extensions a file uses (and
// whether vkadf may read it at all), what the extensions vkadf reads say, and a document that
// tinygltf 2.7.0 accepts.
//
// Why a pre-pass over the JSON. tinygltf 2.7.0 (Debian's) checks two things that compressed
// files break by design, and it has no option to skip either check:
//   - every buffer without a uri in a .glb is filled from the binary chunk, and refused when its
//     byteLength is larger ("Invalid `byteLength'. Must be equal or less than binary size"); in
//     a .gltf such a buffer fails to load outright. EXT_meshopt_compression's fallback buffer is
//     exactly that: a placeholder, with no data, as large as the decompressed views.
//   - a primitive's indices accessor must have a bufferView ("accessor[0] invalid bufferView");
//     a KHR_draco_mesh_compression primitive's accessors have none: the data is in the Draco
//     stream.
// So the file's JSON is parsed first with nlohmann_json (the library tinygltf parses with; only
// when its text can name one of the extensions read here, see may_use_read_extensions), the
// extension objects are read from it with full 64-bit integers (tinygltf::Value keeps integers
// as int), and, only when the file needs it, the JSON handed to tinygltf is rewritten: each
// placeholder buffer becomes a 1-byte data: URI, and a Draco primitive's indices accessor is
// taken out of the primitive (remembered here). Nothing else changes, so tinygltf still checks
// and parses the rest of the document, and a file without these extensions reaches tinygltf
// byte for byte as it was. The alternative of patching tinygltf's Model after a failed parse is
// impossible (the parse stops at the first failure), and vendoring a newer tinygltf would
// leave the Debian package for one that is not.
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "mesh/gltf_internal.h"

namespace vkadf::gltf {

using nlohmann::json;

Error fail(const std::string& name, const std::string& what, ErrorKind kind) {
    return Error{"cannot load glTF '" + name + "': " + what, kind};
}

const char* to_string(MeshoptMode mode) {
    switch (mode) {
        case MeshoptMode::attributes: return "ATTRIBUTES";
        case MeshoptMode::triangles: return "TRIANGLES";
        case MeshoptMode::indices: return "INDICES";
    }
    return "?";
}

const char* to_string(MeshoptFilter filter) {
    switch (filter) {
        case MeshoptFilter::none: return "NONE";
        case MeshoptFilter::octahedral: return "OCTAHEDRAL";
        case MeshoptFilter::quaternion: return "QUATERNION";
        case MeshoptFilter::exponential: return "EXPONENTIAL";
    }
    return "?";
}

bool Document::uses(const std::string& extension) const {
    for (const auto* list : {&extensions_used, &extensions_required})
        for (const std::string& e : *list)
            if (e == extension) return true;
    return false;
}

namespace {

// ---- Which extensions may be ignored -----------------------------------------------------------
// Read: the four this loader implements (and KHR_node_visibility, which hides subtrees).
// Ignored: extensions that cannot change where the surface is (materials, textures, lights,
// metadata, physics, animation) or whose fallback is the right geometry (MSFT_lod: the base
// meshes are the finest level). Refused: extensions known to change the geometry that are not
// read. Anything else is unknown: refused when the file requires it (glTF says a loader must),
// a warning when it is only used (the file is then valid without it).
enum class Support { read, ignored, refused };

struct KnownExtension {
    const char* name;
    Support support;
    const char* advice;  // for refused ones: what to do
};

constexpr KnownExtension kKnown[] = {
    {"KHR_mesh_quantization", Support::read, ""},
    {"EXT_meshopt_compression", Support::read, ""},
    {"KHR_draco_mesh_compression", Support::read, ""},
    {"EXT_mesh_gpu_instancing", Support::read, ""},
    {"KHR_node_visibility", Support::read, ""},
    {"KHR_meshopt_compression", Support::refused,
     "libmeshoptimizer 0.18 predates its codecs; re-export with EXT_meshopt_compression (gltf-transform meshopt) "
     "or without compression (gltf-transform copy)"},
    {"CESIUM_RTC", Support::refused,
     "its positions are relative to a centre that vkadf does not add; re-export with absolute positions"},
    {"MSFT_lod", Support::ignored, ""},
    {"KHR_animation_pointer", Support::ignored, ""},
    {"KHR_materials_variants", Support::ignored, ""},
    {"EXT_mesh_features", Support::ignored, ""},
    {"EXT_instance_features", Support::ignored, ""},
    {"EXT_structural_metadata", Support::ignored, ""},
    {"EXT_mesh_manifold", Support::ignored, ""},
    {"FB_geometry_metadata", Support::ignored, ""},
    {"KHR_physics_rigid_bodies", Support::ignored, ""},
    {"KHR_implicit_shapes", Support::ignored, ""},
    {"KHR_gaussian_splatting", Support::ignored, ""},  // point primitives: no surface either way
};
constexpr const char* kIgnoredPrefixes[] = {"KHR_materials_",  "KHR_texture_",  "EXT_texture_",  "KHR_lights_",
                                            "EXT_lights_",     "MSFT_texture_", "MSFT_packing_", "ADOBE_materials_",
                                            "KHR_techniques_", "KHR_xmp"};

const KnownExtension* find_known(const std::string& name) {
    for (const KnownExtension& k : kKnown)
        if (name == k.name) return &k;
    for (const char* prefix : kIgnoredPrefixes)
        if (name.rfind(prefix, 0) == 0) {
            static const KnownExtension ignored{"", Support::ignored, ""};
            return &ignored;
        }
    return nullptr;
}

Result<void> check_extensions(Document& doc) {
    for (const std::string& e : doc.extensions_used) {
        const KnownExtension* known = find_known(e);
        bool required = false;
        for (const std::string& r : doc.extensions_required) required = required || r == e;
        if (known && known->support == Support::refused)
            return fail(doc.name,
                        "it uses the extension " + e +
                            ", which changes the geometry and which vkadf does not read: " + known->advice,
                        ErrorKind::unsupported);
        if (!known && !required)
            doc.warnings.push_back("extension " + e +
                                   " is not known to vkadf and was ignored (the file does not "
                                   "require it, so it is valid without it)");
    }
    for (const std::string& e : doc.extensions_required) {
        const KnownExtension* known = find_known(e);
        if (known && known->support == Support::refused)
            return fail(doc.name,
                        "it requires the extension " + e +
                            ", which changes the geometry and which vkadf does not read: " + known->advice,
                        ErrorKind::unsupported);
        if (!known)
            return fail(doc.name,
                        "it requires the extension " + e +
                            ", which vkadf does not know; it may change the geometry, so "
                            "vkadf refuses rather than guess. Re-export the file without it",
                        ErrorKind::unsupported);
    }
    return success();
}

// ---- Reading JSON members exactly --------------------------------------------------------------

// A non-negative integer member: absent gives `fallback` (or an error when required); present,
// it must be a JSON integer (or an integral number) below 2^53.
Result<std::uint64_t> get_uint(const json& object, const char* key, const std::string& what, const std::string& name,
                               bool required, std::uint64_t fallback = 0) {
    auto it = object.find(key);
    if (it == object.end()) {
        if (required) return fail(name, what + " has no " + key);
        return fallback;
    }
    const double limit = 9007199254740992.0;  // 2^53: beyond, doubles skip integers
    if (it->is_number_unsigned()) {
        const std::uint64_t v = it->get<std::uint64_t>();
        if (double(v) < limit) return v;
    } else if (it->is_number_integer()) {
        // negative: falls through to the error
    } else if (it->is_number_float()) {
        const double v = it->get<double>();
        if (v >= 0.0 && v < limit && v == std::floor(v)) return std::uint64_t(v);
    }
    return fail(name, what + ": " + key + " is " + it->dump() + ", not a non-negative integer");
}

// An optional index member: -1 when absent.
Result<std::int64_t> get_index(const json& object, const char* key, const std::string& what, const std::string& name) {
    if (!object.contains(key)) return std::int64_t(-1);
    auto v = get_uint(object, key, what, name, true);
    if (!v) return v.error();
    return std::int64_t(*v);
}

const json* extension_of(const json& object, const char* extension) {
    if (!object.is_object()) return nullptr;
    auto exts = object.find("extensions");
    if (exts == object.end() || !exts->is_object()) return nullptr;
    auto it = exts->find(extension);
    return it == exts->end() ? nullptr : &*it;
}

Result<MeshoptView> read_meshopt(const json& ext, std::size_t view, const std::string& name) {
    const std::string what = "bufferView " + std::to_string(view) + "'s EXT_meshopt_compression";
    if (!ext.is_object()) return fail(name, what + " is not a JSON object");
    MeshoptView m;
    struct Field {
        std::uint64_t* value;
        const char* key;
        bool required;
    };
    for (const Field& f : {Field{&m.buffer, "buffer", true}, Field{&m.byte_offset, "byteOffset", false},
                           Field{&m.byte_length, "byteLength", true}, Field{&m.byte_stride, "byteStride", true},
                           Field{&m.count, "count", true}}) {
        auto v = get_uint(ext, f.key, what, name, f.required);
        if (!v) return v.error();
        *f.value = *v;
    }
    auto mode = ext.find("mode");
    const std::string mode_text = mode != ext.end() && mode->is_string() ? mode->get<std::string>() : "";
    if (mode_text == "ATTRIBUTES")
        m.mode = MeshoptMode::attributes;
    else if (mode_text == "TRIANGLES")
        m.mode = MeshoptMode::triangles;
    else if (mode_text == "INDICES")
        m.mode = MeshoptMode::indices;
    else
        return fail(name, what + " has mode " + (mode == ext.end() ? std::string("(none)") : mode->dump()) +
                              "; it must be \"ATTRIBUTES\", \"TRIANGLES\" or \"INDICES\"");
    auto filter = ext.find("filter");
    if (filter != ext.end()) {
        const std::string f = filter->is_string() ? filter->get<std::string>() : "";
        if (f == "NONE")
            m.filter = MeshoptFilter::none;
        else if (f == "OCTAHEDRAL")
            m.filter = MeshoptFilter::octahedral;
        else if (f == "QUATERNION")
            m.filter = MeshoptFilter::quaternion;
        else if (f == "EXPONENTIAL")
            m.filter = MeshoptFilter::exponential;
        else
            return fail(name, what + " has filter " + filter->dump() +
                                  "; it must be \"NONE\", \"OCTAHEDRAL\", \"QUATERNION\" or \"EXPONENTIAL\"");
    }
    return m;
}

// ---- The pre-pass ------------------------------------------------------------------------------

// Reads extensionsUsed/Required and the extension objects vkadf acts on into `doc`; returns
// whether the JSON must be rewritten for tinygltf, after rewriting it in place.
Result<bool> prepass(json& root, bool glb, Document& doc) {
    for (auto [key, list] : {std::pair{"extensionsUsed", &doc.extensions_used},
                             std::pair{"extensionsRequired", &doc.extensions_required}}) {
        auto it = root.find(key);
        if (it == root.end() || !it->is_array()) continue;
        for (const json& e : *it)
            if (e.is_string()) list->push_back(e.get<std::string>());
    }
    if (Result<void> s = check_extensions(doc); !s) return s.error();
    bool rewrite = false;

    // Buffers without data. In a .glb, buffer 0 without a uri is the binary chunk; any other
    // buffer without a uri (and any buffer marked as a meshopt fallback: the extension lets a
    // loader that decodes skip loading it) is a placeholder.
    auto buffers = root.find("buffers");
    if (buffers != root.end() && buffers->is_array()) {
        doc.placeholder.assign(buffers->size(), false);
        doc.declared_length.assign(buffers->size(), 0);
        for (std::size_t i = 0; i < buffers->size(); ++i) {
            json& b = (*buffers)[i];
            if (!b.is_object()) continue;  // tinygltf refuses it
            auto length = get_uint(b, "byteLength", "buffer " + std::to_string(i), doc.name, false);
            if (!length) return length.error();
            doc.declared_length[i] = *length;
            const json* meshopt = extension_of(b, "EXT_meshopt_compression");
            const bool fallback = meshopt && meshopt->is_object() && meshopt->value("fallback", false) == true;
            const bool has_uri = b.contains("uri");
            if (fallback || (!has_uri && !(glb && i == 0))) {
                doc.placeholder[i] = true;
                b["uri"] = "data:application/octet-stream;base64,AA==";  // one zero byte
                b["byteLength"] = 1;
                rewrite = true;
            }
        }
    }

    auto views = root.find("bufferViews");
    if (views != root.end() && views->is_array())
        for (std::size_t i = 0; i < views->size(); ++i)
            if (const json* ext = extension_of((*views)[i], "EXT_meshopt_compression")) {
                auto m = read_meshopt(*ext, i, doc.name);
                if (!m) return m.error();
                doc.meshopt[i] = *m;
            }

    auto meshes = root.find("meshes");
    if (meshes != root.end() && meshes->is_array())
        for (std::size_t m = 0; m < meshes->size(); ++m) {
            json& mesh = (*meshes)[m];
            if (!mesh.is_object()) continue;
            auto primitives = mesh.find("primitives");
            if (primitives == mesh.end() || !primitives->is_array()) continue;
            for (std::size_t p = 0; p < primitives->size(); ++p) {
                json& primitive = (*primitives)[p];
                const json* ext = extension_of(primitive, "KHR_draco_mesh_compression");
                if (!ext) continue;
                const std::string what =
                    "mesh " + std::to_string(m) + " primitive " + std::to_string(p) + "'s KHR_draco_mesh_compression";
                if (!ext->is_object()) return fail(doc.name, what + " is not a JSON object");
                DracoPrimitive d;
                auto view = get_uint(*ext, "bufferView", what, doc.name, true);
                if (!view) return view.error();
                d.buffer_view = *view;
                auto attributes = ext->find("attributes");
                if (attributes == ext->end() || !attributes->is_object())
                    return fail(doc.name, what + " has no attributes object");
                auto position = get_index(*attributes, "POSITION", what + " attributes", doc.name);
                if (!position) return position.error();
                d.position_id = *position;
                auto indices = get_index(primitive, "indices",
                                         "mesh " + std::to_string(m) + " primitive " + std::to_string(p), doc.name);
                if (!indices) return indices.error();
                d.indices = *indices;
                if (primitive.contains("indices")) {
                    primitive.erase("indices");
                    rewrite = true;
                }
                doc.draco[{m, p}] = d;
            }
        }

    auto nodes = root.find("nodes");
    if (nodes != root.end() && nodes->is_array())
        for (std::size_t n = 0; n < nodes->size(); ++n) {
            if (const json* vis = extension_of((*nodes)[n], "KHR_node_visibility")) {
                auto visible = vis->is_object() ? vis->find("visible") : json::const_iterator{};
                if (!vis->is_object() || (visible != vis->end() && !visible->is_boolean()))
                    return fail(doc.name, "node " + std::to_string(n) +
                                              "'s KHR_node_visibility must be an object "
                                              "whose \"visible\" is true or false");
                if (visible != vis->end() && !visible->get<bool>()) doc.hidden.insert(n);
            }
            const json* ext = extension_of((*nodes)[n], "EXT_mesh_gpu_instancing");
            if (!ext) continue;
            const std::string what = "node " + std::to_string(n) + "'s EXT_mesh_gpu_instancing";
            auto attributes = ext->is_object() ? ext->find("attributes") : json::const_iterator{};
            if (!ext->is_object() || attributes == ext->end() || !attributes->is_object())
                return fail(doc.name, what + " has no attributes object");
            GpuInstancing g;
            for (auto [field, key] : {std::pair{&g.translation, "TRANSLATION"}, std::pair{&g.rotation, "ROTATION"},
                                      std::pair{&g.scale, "SCALE"}}) {
                auto v = get_index(*attributes, key, what + " attributes", doc.name);
                if (!v) return v.error();
                *field = *v;
            }
            doc.instancing[n] = g;
        }
    return rewrite;
}

// Whether the JSON text can mention an extension the pre-pass acts on. JSON spells a key either
// literally or with \u escapes, so a text that holds none of the names and no "\u" cannot: such
// a file (most files) goes to tinygltf without a second parse of its JSON, and its extension
// lists are checked from tinygltf's model instead.
bool may_use_read_extensions(const std::uint8_t* text, std::size_t size) {
    const std::string_view s(reinterpret_cast<const char*>(text), size);
    for (const char* needle : {"EXT_meshopt_compression", "KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing",
                               "KHR_node_visibility", "\\u"})
        if (s.find(needle) != std::string_view::npos) return true;
    return false;
}

bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
    return true;  // images are irrelevant to the geometry: skip decoding them (and any failure to)
}

// For in-memory loads: external files are not allowed, so every file access fails.
bool no_file_exists(const std::string&, void*) { return false; }
std::string no_expand(const std::string& path, void*) { return path; }
bool no_read(std::vector<unsigned char>*, std::string* err, const std::string& path, void*) {
    if (err) *err += "external file '" + path + "' cannot be read from an in-memory glTF; ";
    return false;
}
bool no_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; }

// tinygltf 2.7 throws std::out_of_range (vector::at on the empty data) for a .glb buffer that has
// no uri and byteLength 0. Names such a buffer, for the message; empty when there is none.
std::string empty_embedded_buffer(std::string_view text) {
    json root = json::parse(text.begin(), text.end(), nullptr, false);
    if (!root.is_object()) return {};
    auto buffers = root.find("buffers");
    if (buffers == root.end() || !buffers->is_array()) return {};
    for (std::size_t i = 0; i < buffers->size(); ++i) {
        const json& b = (*buffers)[i];
        if (!b.is_object() || b.contains("uri")) continue;
        auto length = b.find("byteLength");
        if (length != b.end() && length->is_number() && length->get<double>() == 0.0)
            return "buffer " + std::to_string(i) +
                   " has no uri and byteLength 0: in a .glb such a buffer is the BIN chunk and must hold data "
                   "(set byteLength to the bytes it uses, or remove the buffer and the views on it)";
    }
    return {};
}

void put_u32(std::vector<std::uint8_t>& out, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out[at + i] = std::uint8_t(v >> (8 * i));
}

}  // namespace

Result<Document> read_document(const std::uint8_t* data, std::size_t size, const std::string& name,
                               const std::string& base_dir, bool allow_files) {
    if (data == nullptr || size == 0) return fail(name, "the file is empty");
    if (size > std::numeric_limits<unsigned int>::max())
        return fail(name, "the file is larger than 4 GiB", ErrorKind::limit);
    const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    const std::uint8_t* json_begin = data;
    std::size_t json_size = size;
    if (glb) {
        // tinygltf reads the 12-byte header and the first chunk header without checking the
        // size first; a short file is refused here instead.
        if (size < 20)
            return fail(name, "the .glb is truncated (" + std::to_string(size) + " bytes, less than its header)");
        std::uint32_t declared = 0, chunk = 0;
        std::memcpy(&declared, data + 8, 4);
        if (declared > size)
            return fail(name, "the .glb is truncated: its header says " + std::to_string(declared) +
                                  " bytes, the file has " + std::to_string(size));
        std::memcpy(&chunk, data + 12, 4);
        json_begin = data + 20;
        json_size = std::uint64_t(chunk) + 20 <= size ? chunk : 0;  // 0: broken, tinygltf says how
    }

    Document doc;
    doc.name = name;
    std::string rewritten;
    const bool prepassed = may_use_read_extensions(json_begin, json_size);
    if (prepassed) {
        // A JSON that nlohmann_json cannot parse is left to tinygltf, whose message says why.
        json root = json::parse(json_begin, json_begin + json_size, nullptr, false);
        if (root.is_object()) {
            auto rewrite = prepass(root, glb, doc);
            if (!rewrite) return rewrite.error();
            if (*rewrite) rewritten = root.dump();
        }
    }

    // The bytes tinygltf parses: the file, or the file with its JSON replaced.
    std::vector<std::uint8_t> patched;
    const std::uint8_t* bytes = data;
    std::size_t length = size;
    if (!rewritten.empty()) {
        if (glb) {
            while (rewritten.size() % 4) rewritten += ' ';   // chunks are 4-byte aligned
            const std::size_t rest = size - 20 - json_size;  // the chunks after the JSON one
            const std::size_t total = 20 + rewritten.size() + rest;
            if (total > std::numeric_limits<std::uint32_t>::max())
                return fail(name, "the .glb is larger than 4 GiB", ErrorKind::limit);
            patched.resize(total);
            std::memcpy(patched.data(), data, 12);
            put_u32(patched, 8, std::uint32_t(total));
            put_u32(patched, 12, std::uint32_t(rewritten.size()));
            std::memcpy(patched.data() + 16, data + 16, 4);
            std::memcpy(patched.data() + 20, rewritten.data(), rewritten.size());
            if (rest) std::memcpy(patched.data() + 20 + rewritten.size(), json_begin + json_size, rest);
        } else {
            patched.assign(rewritten.begin(), rewritten.end());
        }
        bytes = patched.data();
        length = patched.size();
    }

    tinygltf::TinyGLTF parser;
    parser.SetImageLoader(skip_image, nullptr);
    if (!allow_files)
        parser.SetFsCallbacks(tinygltf::FsCallbacks{no_file_exists, no_expand, no_read, no_write, nullptr});
    std::string err, warn;
    bool parsed = false;
    // tinygltf reports bad input through `err`, except where it has a bug; an exception it throws
    // must still come back as this file's error, never end the host.
    try {
        if (glb)
            parsed = parser.LoadBinaryFromMemory(&doc.model, &err, &warn, bytes, static_cast<unsigned int>(length),
                                                 base_dir);
        else
            parsed = parser.LoadASCIIFromString(&doc.model, &err, &warn, reinterpret_cast<const char*>(bytes),
                                                static_cast<unsigned int>(length), base_dir);
    } catch (const std::bad_alloc&) {
        return fail(name, "tinygltf ran out of memory reading it", ErrorKind::out_of_memory);
    } catch (const std::exception& e) {
        const std::string why = empty_embedded_buffer(
            rewritten.empty() ? std::string_view(reinterpret_cast<const char*>(json_begin), json_size) : rewritten);
        return fail(name,
                    why.empty() ? std::string("tinygltf failed on it (") + e.what() + "); the file is malformed" : why);
    }
    if (!parsed) {
        while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
        return fail(name, "tinygltf cannot parse it: " + (err.empty() ? std::string("unknown error") : err));
    }
    if (!prepassed) {
        doc.extensions_used = doc.model.extensionsUsed;
        doc.extensions_required = doc.model.extensionsRequired;
        if (Result<void> s = check_extensions(doc); !s) return s.error();
    }
    // The placeholders' one byte is not data.
    doc.placeholder.resize(doc.model.buffers.size(), false);
    doc.declared_length.resize(doc.model.buffers.size(), 0);
    for (std::size_t i = 0; i < doc.model.buffers.size(); ++i)
        if (doc.placeholder[i]) doc.model.buffers[i].data.clear();
    return doc;
}

}  // namespace vkadf::gltf
