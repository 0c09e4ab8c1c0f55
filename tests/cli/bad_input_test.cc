// The bad-input catalogue (docs/bad_inputs.md): one row per class of bad
// input, each run through the command line. Every row asserts the exit code,
// that the message names the file and the place, and that no output exists.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <regex>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "tests/cli/bad_input.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {

TEST_P(BadInputTest, ExitsWithTheCodeNamesThePlaceAndWritesNothing) {
  const Row& row = GetParam();
  auto path = [this](const std::string& n) { return Path(n); };
  const std::string cmd = row.setup(this, path);
  EXPECT_EQ(Run(cmd), row.exit_code) << row.name << ": " << out_;
  EXPECT_TRUE(std::regex_search(out_, std::regex(row.message))) << row.name << ": " << out_;
  for (const char* out :
       {"out.glb", "out.fbx", "out.dae", "out.json", "out.obj", "out_dir/manifest.json", "report.json", "heat.glb"}) {
    EXPECT_FALSE(Exists(Path(out))) << row.name << " left " << out;
  }
  // No temporary files either.
  std::string listing;
  testing::RunCommand("ls -a '" + Path("") + "'", &listing);
  EXPECT_EQ(listing.find(".tmp"), std::string::npos) << listing;
}

namespace {

using testing::Fixture;

std::string Pose(const std::string& rig) { return "pose --rig '" + rig + "' --out '"; }

// A synthetic example set (RiggedSimple, 6 clip poses) whose manifest a row edits.
std::string SynthSet(CliTest* t, const std::function<std::string(const std::string&)>& path) {
  t->Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " + path("set"));
  return Read(path("set/manifest.json"));
}

// The synthetic set's manifest with `edit` applied to its JSON.
std::string EditedManifest(CliTest* t, const std::function<std::string(const std::string&)>& path,
                           const std::function<void(nlohmann::json*)>& edit) {
  nlohmann::json m = nlohmann::json::parse(SynthSet(t, path));
  edit(&m);
  return m.dump(2);
}

std::string FitManifest(CliTest* t, const std::function<std::string(const std::string&)>& path, const std::string& m) {
  std::ofstream(path("set/bad.json")) << m;
  return "fit '" + path("set/bad.json") + "' --out '" + path("out.glb") + "' --report '" + path("report.json") + "'";
}

const std::string kSimple = "gltf/SimpleSkin.gltf";

// SimpleSkin as a .gltf in path("asset") whose first buffer is the file
// `uri` (relative to the asset's folder; the bytes are written to
// path("outside/buf0.bin") and path("asset/buf0.bin")), or with an image of
// that uri when `image`. Returns the asset's path.
std::string UriAsset(const std::function<std::string(const std::string&)>& path, const std::string& uri,
                     bool image = false) {
  GltfAsset original;
  EXPECT_TRUE(ReadGltf(Fixture("gltf/SimpleSkin.gltf"), &original, nullptr).ok());
  const std::vector<unsigned char>& bytes = original.source->model.buffers[0].data;
  std::filesystem::create_directories(path("asset"));
  std::filesystem::create_directories(path("outside"));
  for (const char* f : {"outside/buf0.bin", "asset/buf0.bin"}) {
    std::ofstream(path(f), std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  nlohmann::json j = nlohmann::json::parse(Read(Fixture("gltf/SimpleSkin.gltf")));
  j["buffers"][0]["uri"] = image ? "buf0.bin" : uri;
  if (image) {
    j["images"] = nlohmann::json::array({{{"uri", uri}}});
    j["textures"] = nlohmann::json::array({{{"source", 0}}});
  }
  std::ofstream(path("asset/x.gltf")) << j.dump();
  return path("asset/x.gltf");
}

std::string SynthFrom(const std::string& rig, const std::function<std::string(const std::string&)>& path) {
  return "synth --rig '" + rig + "' --random 3 --out '" + path("out_dir") + "'";
}

// The synthetic set with its targets in one stacked .npy array (float64),
// the bytes passed through `edit` before they are written, and the
// manifest's examples pointing at it (`with_index`: each with its
// target_index).
std::string NpyManifest(CliTest* t, const std::function<std::string(const std::string&)>& path,
                        const std::function<void(std::string*)>& edit, bool with_index = true) {
  nlohmann::json m = nlohmann::json::parse(SynthSet(t, path));
  std::vector<Eigen::Matrix3Xd> targets;
  long long i = 0;
  for (nlohmann::json& e : m["examples"]) {
    Mesh mesh;
    EXPECT_TRUE(ReadObj(path("set/" + e["target"].get<std::string>()), &mesh, nullptr).ok());
    targets.push_back(mesh.positions);
    e["target"] = "targets.npy";
    if (with_index) e["target_index"] = i++;
  }
  std::string bytes = FormatNpy(targets, false, true);
  edit(&bytes);
  std::ofstream(path("set/targets.npy"), std::ios::binary) << bytes;
  return m.dump(2);
}

const std::string kDae = "fbx/RiggedSimple.dae";

// The Collada fixture's skinned mesh node (the last node of its scene).
std::string DaeMeshNode(const std::string& dae) {
  const size_t i = dae.find("          <node id=\"Cylinder\"");
  EXPECT_NE(i, std::string::npos);
  return dae.substr(i, dae.find("</node>", i) + 7 - i);
}

// The FBX fixture with every node's InheritType set to `type` (binary patch of
// the Properties70 records Blender wrote with 1).
std::string FbxWithInheritType(int type) {
  const std::string record("InheritTypeS\x04\0\0\0enumS\0\0\0\0S\0\0\0\0I", 31);
  std::string bytes = Read(Fixture("fbx/RiggedSimple.fbx"));
  int patched = 0;
  for (size_t at = bytes.find(record); at != std::string::npos; at = bytes.find(record, at + 1)) {
    if (bytes.compare(at + record.size(), 4, std::string("\x01\0\0\0", 4)) != 0) continue;
    bytes[at + record.size()] = static_cast<char>(type);
    ++patched;
  }
  EXPECT_EQ(patched, 6);
  return bytes;
}

INSTANTIATE_TEST_SUITE_P(
    Catalogue, BadInputTest,
    ::testing::Values(
        Row{"truncated GLB",
            [](CliTest* t, auto path) {
              const std::string g = Read(Fixture("gltf/Fox.glb"));
              std::ofstream(path("cut.glb"), std::ios::binary) << g.substr(0, g.size() / 3);
              return Pose(path("cut.glb")) + path("out.json") + "'";
            },
            2, "cut.glb: the GLB header declares [0-9]+ bytes, the file has [0-9]+ \\(truncated\\)"},
        Row{"malformed glTF JSON",
            [](CliTest* t, auto path) {
              std::ofstream(path("bad.gltf")) << Read(Fixture(kSimple)).substr(0, 300);
              return Pose(path("bad.gltf")) + path("out.json") + "'";
            },
            2, "bad.gltf: not a valid glTF file"},
        Row{"glTF accessor claiming 10^9 elements",
            [](CliTest* t, auto path) {
              std::ofstream(path("huge.gltf"))
                  << Replace(Read(Fixture(kSimple)), "\"count\" : 10", "\"count\" : 1000000000");
              return Pose(path("huge.gltf")) + path("out.json") + "'";
            },
            2, "huge.gltf: .*1000000000 elements do not fit in bufferView"},
        Row{"glTF image whose bufferView runs past its buffer (found by fuzzing)",
            [](CliTest* t, auto path) {
              nlohmann::json g = nlohmann::json::parse(Read(Fixture(kSimple)));
              g["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 100}, {"byteLength", 100000}});
              g["images"] = {{{"bufferView", g["bufferViews"].size() - 1}, {"mimeType", "image/png"}}};
              std::ofstream(path("image.gltf")) << g.dump();
              return Pose(path("image.gltf")) + path("out.json") + "'";
            },
            2, "image.gltf: not a valid glTF file: image 0: its bufferView runs past the end of its buffer"},
        Row{"glTF sparse accessor without data claiming 10^9 elements",
            [](CliTest* t, auto path) {
              nlohmann::json g = nlohmann::json::parse(Read(Fixture(kSimple)));
              nlohmann::json& a = g["accessors"][1];  // POSITION
              a.erase("bufferView");
              a["count"] = 1000000000;
              a["sparse"] = {{"count", 1},
                             {"indices", {{"bufferView", 0}, {"componentType", 5123}}},
                             {"values", {{"bufferView", 1}}}};
              std::ofstream(path("sparse.gltf")) << g.dump();
              return Pose(path("sparse.gltf")) + path("out.json") + "'";
            },
            2,
            "sparse.gltf: mesh 0 primitive 0 POSITION \\(accessor 1\\): needs 3000000000 more values than a file "
            "of \\d+ bytes can justify"},
        Row{"glTF with one large accessor read by many channels (memory beyond the file's size)",
            [](CliTest* t, auto path) {
              const size_t keys = 100000;
              std::vector<float> data(5 * keys, 0.0f);
              for (size_t k = 0; k < keys; ++k) {
                data[k] = static_cast<float>(k);
                data[keys + 4 * k + 3] = 1;  // identity rotations
              }
              std::ofstream(path("keys.bin"), std::ios::binary)
                  .write(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(float));
              nlohmann::json g = nlohmann::json::parse(Read(Fixture(kSimple)));
              const int b = static_cast<int>(g["buffers"].size()), v = static_cast<int>(g["bufferViews"].size());
              const int acc = static_cast<int>(g["accessors"].size());
              g["buffers"].push_back({{"uri", "keys.bin"}, {"byteLength", data.size() * sizeof(float)}});
              g["bufferViews"].push_back({{"buffer", b}, {"byteOffset", 0}, {"byteLength", 4 * keys}});
              g["bufferViews"].push_back({{"buffer", b}, {"byteOffset", 4 * keys}, {"byteLength", 16 * keys}});
              g["accessors"].push_back({{"bufferView", v},
                                        {"componentType", 5126},
                                        {"count", keys},
                                        {"type", "SCALAR"},
                                        {"min", {0}},
                                        {"max", {keys - 1}}});
              g["accessors"].push_back(
                  {{"bufferView", v + 1}, {"componentType", 5126}, {"count", keys}, {"type", "VEC4"}});
              nlohmann::json anim = {{"samplers", {{{"input", acc}, {"output", acc + 1}}}},
                                     {"channels", nlohmann::json::array()}};
              for (int c = 0; c < 64; ++c) {
                g["nodes"].push_back({{"name", "extra" + std::to_string(c)}});
                anim["channels"].push_back(
                    {{"sampler", 0}, {"target", {{"node", g["nodes"].size() - 1}, {"path", "rotation"}}}});
              }
              g["animations"].push_back(anim);
              std::ofstream(path("many.gltf")) << g.dump();
              return Pose(path("many.gltf")) + path("out.json") + "'";
            },
            // 16777216 + 2 per byte of a 2 MB file: 41 channels of 500000 values fit, the 42nd does not.
            2,
            "many.gltf: animation 1 channel 41 output \\(accessor 8\\): needs 400000 more values than a file of "
            "\\d+ bytes can justify .* the file claims far more data than it holds"},
        Row{"glTF buffer uri naming a FIFO (reading it would block forever)",
            [](CliTest* t, auto path) {
              mkfifo(path("pipe.bin").c_str(), 0600);
              nlohmann::json g = nlohmann::json::parse(Read(Fixture(kSimple)));
              g["buffers"][0]["uri"] = "pipe.bin";
              std::ofstream(path("fifo.gltf")) << g.dump();
              return Pose(path("fifo.gltf")) + path("out.json") + "'";
            },
            2, "fifo.gltf: not a valid glTF file: .*pipe.bin: not a regular file"},
        Row{"glTF node cycle",
            [](CliTest* t, auto path) {
              std::ofstream(path("cycle.gltf"))
                  << Replace(Read(Fixture(kSimple)), "\"rotation\" : [ 0.0, 0.0, 0.0, 1.0 ]",
                             "\"rotation\" : [ 0.0, 0.0, 0.0, 1.0 ], \"children\" : [ 1 ]");
              return Pose(path("cycle.gltf")) + path("out.json") + "'";
            },
            2, "cycle.gltf: .*(cycle|more than one parent)"},
        Row{"glTF skin joint that does not exist",
            [](CliTest* t, auto path) {
              std::ofstream(path("skin.gltf"))
                  << Replace(Read(Fixture(kSimple)), "\"joints\" : [ 1, 2 ]", "\"joints\" : [ 1, 7 ]");
              return Pose(path("skin.gltf")) + path("out.json") + "'";
            },
            2, "skin.gltf: skins\\[0\\].joints\\[1\\] is 7; it must be an index of nodes \\(3 elements\\)"},
        Row{"glTF with no skinned mesh",
            [](CliTest* t, auto path) {
              std::ofstream(path("noskin.gltf")) << Replace(Read(Fixture(kSimple)), "\"skin\" : 0,", "");
              return Pose(path("noskin.gltf")) + path("out.json") + "'";
            },
            2, "noskin.gltf: has no skinned mesh"},
        Row{"FBX / Collada mesh with no skin",
            [](CliTest* t, auto path) {
              std::string dae = Read(Fixture(kDae));
              dae = Replace(dae, "<instance_controller url=\"#Armature_Cylinder-skin\">",
                            "<instance_geometry url=\"#Cylinder-mesh\">");
              dae = Replace(Replace(dae, "</instance_controller>", "</instance_geometry>"),
                            "<skeleton>#Armature_Node_2</skeleton>", "");
              std::ofstream(path("noskin.dae")) << dae;
              return Pose(path("noskin.dae")) + path("out.json") + "'";
            },
            2, "noskin.dae: node 'Cylinder': 1 of its 1 meshes have no skin(.|\n)*noskin.dae: has no skinned mesh"},
        Row{"Collada skin without inverse bind matrices (no bind pose)",
            [](CliTest* t, auto path) {
              std::ofstream(path("nobind.dae")) << Replace(
                  Read(Fixture(kDae)),
                  "<input semantic=\"INV_BIND_MATRIX\" source=\"#Armature_Cylinder-skin-bind_poses\"/>", "");
              return Pose(path("nobind.dae")) + path("out.json") + "'";
            },
            2, "nobind.dae: not a readable Collada file: "},
        Row{"FBX / Collada with several skinned meshes and no --mesh",
            [](CliTest* t, auto path) {
              const std::string dae = Read(Fixture(kDae));
              const std::string node = DaeMeshNode(dae);
              std::ofstream(path("two.dae"))
                  << Replace(dae, node,
                             node + "\n" + Replace(node, "id=\"Cylinder\" name=\"Cylinder\"",
                                                   "id=\"Cylinder2\" name=\"Cylinder2\""));
              return "bind --rig '" + path("two.dae") + "' --out '" + path("out.glb") + "'";
            },
            1, "two.dae: has 2 skinned meshes \\(has 'Cylinder', 'Cylinder2'\\); choose one with --mesh"},
        Row{"FBX joint with segment scale compensate under a scaled parent (InheritType 2)",
            [](CliTest* t, auto path) {
              const std::string bytes = FbxWithInheritType(2);
              std::ofstream(path("ssc.fbx"), std::ios::binary).write(bytes.data(), bytes.size());
              return Pose(path("ssc.fbx")) + path("out.json") + "'";
            },
            2, "ssc.fbx: node 'Armature': InheritType 2 \\(segment scale compensate\\) under 'Node_0', scaled "
               "\\(100, 100, 100\\)"},
        Row{"FBX / Collada naming a texture file that does not exist (not an error: textures are not read)",
            [](CliTest* t, auto path) {
              std::ofstream(path("tex.dae")) << Replace(
                  Read(Fixture(kDae)), "<library_images/>",
                  "<library_images><image id=\"skin-png\"><init_from>missing_skin.png</init_from></image>"
                  "</library_images>");
              return "inspect '" + path("tex.dae") + "'";
            },
            0, "tex.dae: Collada: Z up, 100 cm per unit -> Y up, metres .* 1 skinned mesh nodes"},
        Row{"Collada output asked for (skinfit writes glTF and FBX)",
            [](CliTest* t, auto path) {
              return "bind --rig '" + Fixture("fbx/RiggedSimple.fbx") + "' --out '" + path("out.dae") + "'";
            },
            1, "--out .*out.dae: skinfit reads Collada rigs but writes glTF \\(.glb, .gltf\\) or FBX \\(.fbx\\)"},
        Row{"FBX output of a multi-weight enveloping fit (FBX holds one weight per joint and vertex)",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --mode mwe --out '" + path("out.fbx") + "'";
            },
            2, "out.fbx: FBX output: multi-weight enveloping \\(--mode mwe\\) has 12 weights per joint and vertex"},
        Row{"Collada whose one damaged byte makes assimp allocate without bound (found by fuzzing)",
            [](CliTest* t, auto path) {
              std::string dae = Read(Fixture(kDae));
              EXPECT_EQ(dae.substr(10400, 16), "23 21 21 19 19 1");
              dae[10413] = '\x8a';  // "19" -> "1\x8a" in the polylist's indices
              std::ofstream(path("damaged.dae"), std::ios::binary) << dae;
              return Pose(path("damaged.dae")) + path("out.json") + "'";
            },
            2, "damaged.dae: the parser needed more than [0-9]+ MB of memory for it, the limit for a file of its size"},
        Row{"BVH missing brace",
            [](CliTest* t, auto path) {
              std::ofstream(path("brace.bvh"))
                  << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nMOTION\nFrames: 1\nFrame Time: 1\n0\n";
              return Pose(path("brace.bvh")) + path("out.json") + "'";
            },
            2, "brace.bvh:6: missing '\\}' for joint 'A'"},
        Row{"BVH wrong channel count",
            [](CliTest* t, auto path) {
              std::ofstream(path("chan.bvh")) << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation "
                                                 "Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n0 0\n";
              return Pose(path("chan.bvh")) + path("out.json") + "'";
            },
            2, "chan.bvh:6: CHANNELS says 3 channels for joint 'A' but '\\}' is not a channel name"},
        Row{"BVH frame with too few numbers",
            [](CliTest* t, auto path) {
              std::ofstream(path("few.bvh")) << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation "
                                                "Yrotation\n}\nMOTION\nFrames: 2\nFrame Time: 1\n0 0\n5\n";
              return Pose(path("few.bvh")) + path("out.json") + "'";
            },
            2, "few.bvh:11: frame 1 has 1 numbers, expected 2"},
        Row{"BVH value that is not a number",
            [](CliTest* t, auto path) {
              std::ofstream(path("nan.bvh")) << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 "
                                                "Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\nNaN\n";
              return Pose(path("nan.bvh")) + path("out.json") + "'";
            },
            2, "nan.bvh:10: frame 0: 'NaN' is not a number"},
        Row{"BVH claiming 10^9 frames",
            [](CliTest* t, auto path) {
              std::ofstream(path("huge.bvh")) << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 "
                                                 "Xrotation\n}\nMOTION\nFrames: 1000000000\nFrame Time: 1\n0\n";
              return Pose(path("huge.bvh")) + path("out.json") + "'";
            },
            2, "huge.bvh:10: file declares 1000000000 frames but has only 1 lines of motion"},
        Row{"BVH duplicate joint names",
            [](CliTest* t, auto path) {
              std::ofstream(path("dup.bvh"))
                  << "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nJOINT A\n{\nOFFSET 0 1 0\nEnd "
                     "Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n0\n";
              return Pose(path("dup.bvh")) + path("out.json") + "'";
            },
            2, "dup.bvh:6: duplicate joint name 'A'"},
        Row{"BVH frames out of range",
            [](CliTest* t, auto path) {
              return Pose(Fixture("bvh/bvhpython_test_freebvh.bvh")) + path("out.json") + "' --frames 10:100";
            },
            2, "bvhpython_test_freebvh.bvh: --frames '10:100': frame 100 is past the last frame, 68"},
        Row{"OBJ face index out of range",
            [](CliTest* t, auto path) {
              std::ofstream(path("bad.obj")) << "v 0 0 0\nv 1 0 0\nf 1 2 3\n";
              return "inspect '" + path("bad.obj") + "'";
            },
            2, "bad.obj:3: face refers to vertex '3' but 2 vertices are defined"},
        Row{"OBJ Inf coordinate",
            [](CliTest* t, auto path) {
              std::ofstream(path("inf.obj")) << "v 0 0 0\nv 1 inf 0\n";
              return "inspect '" + path("inf.obj") + "'";
            },
            2, "inf.obj:2: 'inf' is not a finite number"},
        Row{"rig of a mesh that is not closed",
            [](CliTest* t, auto path) {
              std::ofstream(path("open.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n";
              return "rig '" + path("open.obj") + "' --template biped --out '" + path("out.glb") + "'";
            },
            2, "open.obj: the mesh is not closed: 3 boundary edges in 1 holes after welding coincident vertices "
               "\\(4 of 4\\); rig needs every edge shared by exactly two triangles"},
        Row{"rig of a mesh of several pieces",
            [](CliTest* t, auto path) {
              std::ofstream(path("two.obj"))
                  << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
                  << "v 5 0 0\nv 6 0 0\nv 5 1 0\nv 5 0 1\nf 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n";
              return "rig '" + path("two.obj") + "' --template quadruped --out '" + path("out.glb") + "'";
            },
            2, "two.obj: the mesh is 2 pieces \\(4, 4 welded vertices\\) after welding coincident vertices \\(8 of 8\\); "
               "rig needs one connected piece"},
        Row{"rig template that is not a skinned rig file",
            [](CliTest* t, auto path) {
              return "rig " + Fixture("gltf/CesiumMan.glb") + " --template '" + path("tpl.bvh") + "' --out '" +
                     path("out.glb") + "'";
            },
            2, "tpl.bvh \\(the template: biped, quadruped or a skinned glTF\\): .*not a rig file"},
        Row{"missing input file",
            [](CliTest* t, auto path) { return Pose(path("nowhere.glb")) + path("out.json") + "'"; }, 2,
            "nowhere.glb: cannot open"},
        Row{"unknown animation",
            [](CliTest* t, auto path) { return Pose(Fixture("gltf/Fox.glb")) + path("out.json") + "' --clip Swim"; }, 2,
            "Fox.glb: no animation 'Swim'"},
        Row{"manifest with invalid JSON",
            [](CliTest* t, auto path) { return FitManifest(t, path, SynthSet(t, path).substr(0, 200)); }, 2,
            "bad.json:[0-9]+: invalid JSON"},
        Row{"manifest target with the wrong vertex count",
            [](CliTest* t, auto path) {
              const std::string m = SynthSet(t, path);
              std::ofstream(path("set/targets/clip0_002.obj")) << "v 0 0 0\n";
              return FitManifest(t, path, m);
            },
            2, "bad.json: example 'clip0_002': target .*clip0_002.obj has 1 vertices, the rig has 96"},
        Row{"manifest target with NaN",
            [](CliTest* t, auto path) {
              const std::string m = SynthSet(t, path);
              std::ofstream(path("set/targets/clip0_001.obj")) << "v 0 nan 0\n";
              return FitManifest(t, path, m);
            },
            2, "example 'clip0_001': .*clip0_001.obj:1: 'nan' is not a finite number"},
        Row{"manifest target that is a device or a folder (/dev/zero would never end)",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, EditedManifest(t, path, [](nlohmann::json* m) {
                                   (*m)["examples"][1]["target"] = "/dev/zero";
                                   (*m)["examples"][2]["target"] = "targets";
                                 }));
            },
            2, "bad.json: example 'clip0_001': /dev/zero: not a regular file \\(a pipe or a device\\)"},
        Row{"manifest with an unknown joint",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, EditedManifest(t, path, [](nlohmann::json* m) {
                                   nlohmann::json& e = (*m)["examples"][0];
                                   e.erase("clip");
                                   e.erase("time");
                                   e["pose"] = {{"Elbow", {{"rotation", {0, 0, 0, 1}}}}};
                                 }));
            },
            2, "example 'clip0_000': unknown joint 'Elbow'"},
        Row{"manifest with a missing clip",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, Replace(SynthSet(t, path), "\"clip\": 0,", "\"clip\": 4,"));
            },
            2, "example 'clip0_000': .* has no animation '4'"},
        Row{"manifest time out of range",
            [](CliTest* t, auto path) {
              return FitManifest(
                  t, path, EditedManifest(t, path, [](nlohmann::json* m) { (*m)["examples"][0]["time"] = 99.0; }));
            },
            2, "example 'clip0_000': time 99.000000 is outside animation"},
        Row{"manifest frame out of range",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, EditedManifest(t, path, [](nlohmann::json* m) {
                                   nlohmann::json& e = (*m)["examples"][0];
                                   e.erase("clip");
                                   e.erase("time");
                                   e["pose_source"] = Fixture("bvh/bvhpython_test_freebvh.bvh");
                                   e["frame"] = 500;
                                 }));
            },
            2, "example 'clip0_000': frame 500 is out of range"},
        Row{"manifest duplicate example names",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"name\": \"clip0_001\"", "\"name\": \"clip0_000\""));
            },
            2, "examples\\[1\\] 'clip0_000': duplicate example name"},
        Row{"output path equal to an input path",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              std::string ignored;
              testing::RunCommand("cp '" + Fixture("gltf/RiggedSimple.glb") + "' '" + path("rig.glb") + "'", &ignored);
              std::string m = Read(path("set/manifest.json"));
              std::ofstream(path("set/manifest.json"))
                  << std::regex_replace(m, std::regex("\"rig\": \"[^\"]*\""), "\"rig\": \"" + path("rig.glb") + "\"");
              return "fit -q '" + path("set/manifest.json") + "' --out '" + path("rig.glb") + "'";
            },
            2, "rig.glb: is an input of this run.*; choose another output"},
        Row{"unwritable output folder",
            [](CliTest* t, auto path) { return Pose(Fixture(kSimple)) + "/nonexistent-dir/out.json'"; }, 4,
            "error: /nonexistent-dir/out.json: cannot create a file"},
        Row{"one output of a fit unwritable (the others are not written either)",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' -k 2 --out '" + path("out.glb") + "' --heatmap '" +
                     path("heat.glb") + "' --report /nonexistent-dir/report.json";
            },
            4, "error: /nonexistent-dir/report.json: cannot create a file in '/nonexistent-dir'"},
        Row{"holdout of a clip no example uses",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, Replace(SynthSet(t, path), "\"every\": 5", "\"clips\": [\"Swim\"]"));
            },
            2, "bad.json: holdout: no example is posed from clip 'Swim' \\(the rig has"},
        Row{"holdout pattern that matches no example",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, Replace(SynthSet(t, path), "\"every\": 5", "\"pattern\": \"walk_*\""));
            },
            2, "bad.json: holdout: no example name matches the pattern 'walk_\\*'"},
        Row{"a glTF target without the rig's mesh node",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(Replace(SynthSet(t, path), "\"targets/clip0_000.obj\"",
                                                 "\"" + Fixture("gltf/RiggedSimple.glb") + "\""),
                                         "\"examples\": [", "\"target_object\": \"Lamp\", \"examples\": ["));
            },
            2, "example 'clip0_000': .*RiggedSimple.glb: no mesh node 'Lamp'; it has '"},
        Row{"a glTF frame pose beyond the clip",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, Replace(SynthSet(t, path), "\"time\": 0.04166661947965622", "\"frame\": 240"));
            },
            2, "example 'clip0_000': time 10.000000 \\(frame 240 at 24 fps, the default; set \"fps\"\\) is outside"},
        Row{"a clip that the pose source lacks",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, Replace(SynthSet(t, path), "\"clip\": 0", "\"clip\": \"Dance\""));
            },
            2, "example 'clip0_000': .*RiggedSimple.glb has no animation 'Dance' \\(has "},
        Row{"a target object the OBJ does not have",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"examples\": [", "\"target_object\": \"Lamp\", \"examples\": ["));
            },
            2, "example 'clip0_000': .*clip0_000.obj: has no object 'Lamp'; it has no objects"},
        Row{"a target rest mesh that does not match the rig's rest positions",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"examples\": [",
                                         "\"target_rest\": \"targets/clip0_003.obj\", \"examples\": ["));
            },
            2, "bad.json: target_rest: .*clip0_003.obj: [0-9]+ of the rig's 96 rest vertices have no vertex within"},
        Row{"a morph target the glTF does not have",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"target\": \"targets/clip0_000.obj\"",
                                         "\"morph\": \"Smile\", \"target\": \"" + Fixture("gltf/RiggedSimple.glb") + "\""));
            },
            2, "example 'clip0_000': .*RiggedSimple.glb: node '.*': mesh '.*' has no morph target 'Smile' \\(it has no "
               "morph targets\\)"},
        Row{"a morph target asked of an OBJ",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"target\": \"targets/clip0_000.obj\"",
                                         "\"morph\": 0, \"target\": \"targets/clip0_000.obj\""));
            },
            2, "example 'clip0_000': .*clip0_000.obj: morph target '0': morph targets are read from glTF files"},
        Row{"a .npy target that is not a .npy file",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, NpyManifest(t, path, [](std::string* b) { *b = "v 1 2 3\n"; }));
            },
            2, "example 'clip0_000': .*targets.npy: not a .npy file"},
        Row{"a .npy target of integers",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 NpyManifest(t, path, [](std::string* b) { *b = Replace(*b, "'<f8'", "'<i8'"); }));
            },
            2, "targets.npy: dtype '<i8' is not supported: write little-endian float32 or float64"},
        Row{"a .npy target of the wrong shape",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 NpyManifest(t, path, [](std::string* b) { *b = Replace(*b, ", 3)", ", 2)"); }));
            },
            2, "targets.npy: shape \\(6, 96, 2\\) is not \\(vertices, 3\\) or \\(targets, vertices, 3\\)"},
        Row{"a truncated .npy target",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, NpyManifest(t, path, [](std::string* b) { b->resize(b->size() - 8); }));
            },
            2, "targets.npy: holds 1727 values, its shape needs 1728 \\(truncated\\)"},
        Row{"a .npy array of several targets without target_index",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, NpyManifest(t, path, [](std::string*) {}, false));
            },
            2, "example 'clip0_000': .*targets.npy holds 6 targets: give 'target_index'"},
        Row{"a target_index beyond the .npy array",
            [](CliTest* t, auto path) {
              return FitManifest(
                  t, path, Replace(NpyManifest(t, path, [](std::string*) {}), "\"target_index\": 5", "\"target_index\": 9"));
            },
            2, "example 'clip0_005': .*targets.npy: target_index 9 is out of range \\(the array holds 6 targets\\)"},
        Row{"a target_index on an OBJ target",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 Replace(SynthSet(t, path), "\"target\": \"targets/clip0_000.obj\"",
                                         "\"target\": \"targets/clip0_000.obj\", \"target_index\": 0"));
            },
            2, "examples\\[0\\] 'clip0_000': 'target_index' picks a target of a .npy array; the target is "
               "targets/clip0_000.obj"},
        Row{"a non-finite value in a .npy target",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, NpyManifest(t, path, [](std::string* b) {
                                   const double nan = std::numeric_limits<double>::quiet_NaN();
                                   std::memcpy(&(*b)[b->size() - 8 * 3 * 96 + 8 * 16], &nan, 8);
                                 }));
            },
            2, "example 'clip0_005': .*targets.npy: target 5, vertex 5 is not finite"},
        Row{"a glTF buffer uri that leaves the asset's folder",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, "../outside/buf0.bin"), path); }, 2,
            "asset/x.gltf: buffers\\[0\\].uri '../outside/buf0.bin' leaves the asset's folder: an asset may "
            "reference only files inside its own folder \\(--allow-external-uris lifts this rule"},
        Row{"a glTF buffer uri that leaves the folder percent-encoded",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, "%2e%2e/outside/buf0.bin"), path); }, 2,
            "buffers\\[0\\].uri '%2e%2e/outside/buf0.bin' leaves the asset's folder"},
        Row{"a glTF buffer uri that is an absolute path",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, path("outside/buf0.bin")), path); }, 2,
            "buffers\\[0\\].uri '.*outside/buf0.bin' is an absolute path"},
        Row{"a glTF buffer uri with the file: scheme",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, "file://" + path("outside/buf0.bin")), path); },
            2, "buffers\\[0\\].uri 'file://.*' is a 'file:' uri"},
        Row{"a glTF buffer reached through a symbolic link to outside",
            [](CliTest*, auto path) {
              const std::string rig = UriAsset(path, "link.bin");
              std::filesystem::create_symlink(path("outside/buf0.bin"), path("asset/link.bin"));
              return SynthFrom(rig, path);
            },
            2, "buffers\\[0\\].uri 'link.bin' resolves through a symbolic link to .*outside/buf0.bin, outside "
               "the asset's folder"},
        Row{"a glTF image uri that leaves the asset's folder",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, "../outside/buf0.bin", true), path); }, 2,
            "asset/x.gltf: images\\[0\\].uri '../outside/buf0.bin' leaves the asset's folder"},
        Row{"a batch job name that is a path",
            [](CliTest*, auto path) {
              std::ofstream(path("jobs.jsonl")) << "{\"name\": \"../escape\", \"manifest\": \"m.json\"}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "jobs.jsonl:1: 'name' must be a file name \\(no '/', '\\\\' or '#', not starting with '.', no "
               "control characters\\): a job writes inside --out-dir only"},
        Row{"a batch job whose name is not a string",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              std::ofstream(path("jobs.jsonl")) << "{\"name\": 5, \"manifest\": \"set/manifest.json\"}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "#line1: bad_input \\(.*jobs.jsonl:1: 'name' must be a string"},
        Row{"a batch job whose manifest is not a string",
            [](CliTest*, auto path) {
              std::ofstream(path("jobs.jsonl")) << "\n{\"name\": \"a\", \"manifest\": [\"m.json\"]}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "jobs.jsonl:2: job 'a': 'manifest' must be a non-empty string"},
        Row{"a batch job line with an unknown key",
            [](CliTest*, auto path) {
              std::ofstream(path("jobs.jsonl")) << "{\"name\": \"a\", \"manifets\": \"m.json\"}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "jobs.jsonl:1: job 'a': unknown key 'manifets' \\(did you mean 'manifest'\\?\\)"},
        Row{"a batch job name longer than a file name allows",
            [](CliTest*, auto path) {
              std::ofstream(path("jobs.jsonl")) << "{\"name\": \"" << std::string(300, 'n') << "\", \"manifest\": \"m\"}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "jobs.jsonl:1: 'name' is 300 bytes long; at most 128"},
        Row{"a batch option beyond its integer type",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              std::ofstream(path("jobs.jsonl"))
                  << "{\"name\": \"k\", \"manifest\": \"set/manifest.json\", \"options\": {\"max-influences\": 4294967300}}\n";
              return "batch '" + path("jobs.jsonl") + "' --out-dir '" + path("out_dir") + "'";
            },
            2, "option 'max-influences' must be an integer from 1 to 8, got 4294967300"},
        Row{"eval's heatmap onto its rig",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              std::string ignored;
              testing::RunCommand("cp '" + Fixture("gltf/RiggedSimple.glb") + "' '" + path("r.glb") + "'", &ignored);
              return "eval '" + path("set/manifest.json") + "' --rig '" + path("r.glb") + "' --heatmap '" +
                     path("r.glb") + "'";
            },
            2, "r.glb: is an input of this run; choose another output"},
        Row{"eval's report onto its manifest",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "eval '" + path("set/manifest.json") + "' --rig " + Fixture("gltf/RiggedSimple.glb") +
                     " --report '" + path("set/manifest.json") + "'";
            },
            2, "set/manifest.json: is an input of this run; choose another output"},
        Row{"bind's output onto its rig (through a symbolic link)",
            [](CliTest* t, auto path) {
              std::string ignored;
              testing::RunCommand("cp '" + Fixture("gltf/RiggedSimple.glb") + "' '" + path("r.glb") + "'", &ignored);
              std::filesystem::create_symlink(path("r.glb"), path("link.glb"));
              return "bind --rig '" + path("r.glb") + "' --out '" + path("link.glb") + "'";
            },
            2, "link.glb: is an input of this run \\(.*r.glb\\); choose another output"},
        Row{"more joints than the fit takes",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --max-joints 3 --out '" + path("out.glb") + "'";
            },
            2, "set/manifest.json: the fit would have 4 joints \\(4 in the rig, 0 listed helpers, up to 0 placed "
               "ones\\); the limit is 3 \\(--max-joints raises it, up to 16384"},
        Row{"more helpers in a manifest than a fit takes",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, EditedManifest(t, path, [](nlohmann::json* m) {
                                   (*m)["helpers"] = nlohmann::json::array();
                                   for (int i = 0; i < 257; ++i) (*m)["helpers"].push_back(nlohmann::json::object());
                                 }));
            },
            2, "bad.json: field 'helpers' lists 257 helpers; a fit takes at most 256"},
        Row{"smoothing passes below zero",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --smoothing-passes -1 --out '" + path("out.glb") + "'";
            },
            1, "--smoothing-passes must be an integer from 0 to 100, got -1"},
        Row{"a billion smoothing passes",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --smoothing-passes 1000000000 --out '" + path("out.glb") +
                     "'";
            },
            1, "--smoothing-passes must be an integer from 0 to 100, got 1000000000"},
        Row{"a billion rest refinements",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --refine-rest 1000000000 --out '" + path("out.glb") + "'";
            },
            1, "--refine-rest must be an integer from 0 to 100, got 1000000000"},
        Row{"a text input over the size limit",
            [](CliTest* t, auto path) {
              const std::string m = SynthSet(t, path);
              std::ofstream obj(path("set/targets/clip0_000.obj"), std::ios::app);
              for (int i = 0; i < 40000; ++i) obj << "# padding to pass one mebibyte\n";
              obj.close();
              return "fit '" + path("set/manifest.json") + "' --max-input-mb 1 --out '" + path("out.glb") + "'";
            },
            2, "clip0_000.obj: [0-9]+ bytes, over the 1 MiB limit on text inputs \\(--max-input-mb raises it\\)"},
        Row{"a .npy target whose header is not a dict",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, NpyManifest(t, path, [](std::string* b) {
                                   const size_t close = b->find('}');
                                   (*b)[close] = ' ';
                                 }));
            },
            2, "targets.npy: the header is not a dict literal \\(\\{...\\}\\): not a NumPy header"},
        Row{"an unknown manifest key",
            [](CliTest* t, auto path) {
              return FitManifest(t, path, EditedManifest(t, path, [](nlohmann::json* m) { (*m)["holdout_evry"] = 5; }));
            },
            2, "bad.json: unknown field 'holdout_evry' \\(did you mean 'holdout'\\?\\)"},
        Row{"an unknown key in an example",
            [](CliTest* t, auto path) {
              return FitManifest(t, path,
                                 EditedManifest(t, path, [](nlohmann::json* m) { (*m)["examples"][2]["wieght"] = 2; }));
            },
            2, "examples\\[2\\] 'clip0_002': unknown field 'wieght' \\(did you mean 'weight'\\?\\)"},
        Row{"a glTF default scene that does not exist",
            [](CliTest*, auto path) {
              std::ofstream(path("s.gltf")) << Replace(Read(Fixture(kSimple)), "\"scene\" : 0", "\"scene\" : 9");
              return Pose(path("s.gltf")) + path("out.json") + "'";
            },
            2, "s.gltf: scene is 9; it must be an index of scenes \\(1 element\\)"},
        Row{"glTF indices that are negative",
            [](CliTest*, auto path) {
              std::ofstream(path("s.gltf")) << Replace(Read(Fixture(kSimple)), "\"indices\" : 0", "\"indices\" : -3");
              return Pose(path("s.gltf")) + path("out.json") + "'";
            },
            2, "s.gltf: meshes\\[0\\].primitives\\[0\\].indices is -3; it must be an index of accessors"},
        Row{"a glTF translation that is not numbers",
            [](CliTest*, auto path) {
              nlohmann::json j = nlohmann::json::parse(Read(Fixture(kSimple)));
              j["nodes"][1]["translation"] = "abc";
              std::ofstream(path("s.gltf")) << j.dump();
              return Pose(path("s.gltf")) + path("out.json") + "'";
            },
            2, "s.gltf: nodes\\[1\\].translation is \"abc\"; it must be an array of 3 finite numbers"},
        Row{"a glTF node translation that overflows the rest pose",
            [](CliTest*, auto path) {
              nlohmann::json j = nlohmann::json::parse(Read(Fixture(kSimple)));
              j["nodes"][1]["translation"] = nlohmann::json::array({1e308, 0.0, 0.0});
              j["nodes"][2]["translation"] = nlohmann::json::array({1e308, 0.0, 0.0});
              std::ofstream(path("s.gltf")) << j.dump();
              return Pose(path("s.gltf")) + path("out.json") + "'";
            },
            2, "s.gltf: .*joint '.*': its rest world transform is not finite"},
        Row{"a target coordinate of 1e300",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              std::string obj = Read(path("set/targets/clip0_003.obj"));
              const size_t v = obj.find("\nv ");
              obj.replace(v, obj.find('\n', v + 1) - v, "\nv 1e300 0 0");
              std::ofstream(path("set/targets/clip0_003.obj")) << obj;
              return "fit '" + path("set/manifest.json") + "' --out '" + path("out.glb") + "'";
            },
            2, "example 'clip0_003': target .*clip0_003.obj: vertex 0 is at \\(1e\\+300, 0, 0\\), more than 1e6 times "
               "the rig's size from it: not a pose of this rig"},
        Row{"a glTF buffer uri that names the asset's folder",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, "."), path); }, 2,
            "asset/x.gltf: buffers\\[0\\].uri '.' names the asset's folder, not a file"},
        Row{"an empty glTF buffer uri",
            [](CliTest*, auto path) { return SynthFrom(UriAsset(path, ""), path); }, 2,
            "asset/x.gltf: buffers\\[0\\].uri '' names the asset's folder, not a file"},
        Row{"synth arm effects at a joint without a deforming parent and child",
            [](CliTest* t, auto path) {
              return "synth --rig " + Fixture("gltf/RiggedSimple.glb") +
                     " --random 10 --deform arm --helper-joint node2 --out '" + path("set") + "'";
            },
            2, "RiggedSimple.glb: joint 'node2' must deform and have a deforming parent and child"},
        Row{"coverage map asked with the prior rule off",
            [](CliTest* t, auto path) {
              SynthSet(t, path);
              return "fit '" + path("set/manifest.json") + "' --prior-strength 0 --out '" + path("out.glb") +
                     "' --coverage-map '" + path("heat.glb") + "'";
            },
            2, "heat.glb: no coverage map: the prior rule did not run"}));

}  // namespace
}  // namespace skinfit
