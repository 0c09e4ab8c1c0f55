// The rule for files an asset references (io/uri_rule.h), on each escape
// form, and through the glTF reader on a real asset whose buffer is moved
// out of its folder.
#include "io/uri_rule.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

namespace fs = std::filesystem;

class UriRuleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "skinfit_uri_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    root_ = tmpl;
    fs::create_directories(root_ / "asset" / "sub");
    fs::create_directories(root_ / "outside");
    std::ofstream(root_ / "outside" / "secret.bin") << "token";
    std::ofstream(root_ / "asset" / "sub" / "b.bin") << "inside";
  }
  void TearDown() override { fs::remove_all(root_); }
  Status Check(const std::string& uri, ExternalUris rule = ExternalUris::kInsideAssetFolder) {
    return CheckAssetUri("x.gltf", (root_ / "asset").string(), "buffers[0].uri", uri, rule);
  }
  fs::path root_;
};

TEST_F(UriRuleTest, EachEscapeFormIsRefusedAndNamed) {
  const struct {
    const char* uri;
    const char* why;
  } cases[] = {
      {"../outside/secret.bin", "leaves the asset's folder"},
      {"sub/../../outside/secret.bin", "leaves the asset's folder"},
      {"%2e%2e/outside/secret.bin", "leaves the asset's folder"},
      {"sub%2F..%2F..%2Foutside/secret.bin", "leaves the asset's folder"},
      {"/etc/passwd", "is an absolute path"},
      {"%2Fetc/passwd", "is an absolute path"},
      {"file:///etc/passwd", "is a 'file:' uri"},
      {"http://example.com/b.bin", "is a 'http:' uri"},
      {"C:/b.bin", "is a 'C:' uri"},
      {"..\\outside\\secret.bin", "leaves the asset's folder"},
      {"b%zz.bin", "has a % not followed by two hex digits"},
  };
  for (const auto& c : cases) {
    const Status s = Check(c.uri);
    ASSERT_EQ(s.code(), StatusCode::kBadInput) << c.uri;
    EXPECT_NE(s.message().find(std::string("x.gltf: buffers[0].uri '") + c.uri + "' " + c.why), std::string::npos)
        << s.message();
    EXPECT_NE(s.message().find("--allow-external-uris"), std::string::npos) << s.message();
    EXPECT_TRUE(Check(c.uri, ExternalUris::kAllow).ok()) << c.uri;
  }
  for (const char* fine : {"sub/b.bin", "./sub/b.bin", "sub/../sub/b.bin", "sub%2Fb.bin", "missing.bin",
                           "data:application/octet-stream;base64,AAAA"}) {
    EXPECT_TRUE(Check(fine).ok()) << fine << ": " << Check(fine).message();
  }
}

TEST_F(UriRuleTest, SymbolicLinksAreFollowed) {
  fs::create_symlink(root_ / "outside" / "secret.bin", root_ / "asset" / "link.bin");
  fs::create_directory_symlink(root_ / "outside", root_ / "asset" / "dirlink");
  fs::create_symlink(root_ / "asset" / "sub" / "b.bin", root_ / "asset" / "inner.bin");
  for (const char* uri : {"link.bin", "dirlink/secret.bin"}) {
    const Status s = Check(uri);
    ASSERT_FALSE(s.ok()) << uri;
    EXPECT_NE(s.message().find("resolves through a symbolic link to"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("outside the asset's folder"), std::string::npos) << s.message();
  }
  EXPECT_TRUE(Check("inner.bin").ok());
  // The asset's folder reached through a link is still the asset's folder.
  fs::create_directory_symlink(root_ / "asset", root_ / "alias");
  EXPECT_TRUE(CheckAssetUri("x.gltf", (root_ / "alias").string(), "buffers[0].uri", "sub/b.bin",
                            ExternalUris::kInsideAssetFolder)
                  .ok());
}

// SimpleSkin with its first buffer moved to a file: read when the file is
// in the asset's folder, refused (buffer or image) when it is outside, read
// with the rule lifted.
TEST_F(UriRuleTest, TheGltfReaderAppliesTheRule) {
  GltfAsset original;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/SimpleSkin.gltf"), &original, nullptr).ok());
  const std::vector<unsigned char>& bytes = original.source->model.buffers[0].data;
  for (const fs::path& where : {root_ / "asset" / "sub" / "buf0.bin", root_ / "outside" / "buf0.bin"}) {
    std::ofstream(where, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  std::string text;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("gltf/SimpleSkin.gltf"), &text).ok());
  auto write = [&](const std::string& uri, bool image) {
    nlohmann::json j = nlohmann::json::parse(text);
    j["buffers"][0]["uri"] = image ? "sub/buf0.bin" : uri;
    if (image) j["images"] = nlohmann::json::array({{{"uri", uri}}});
    const std::string path = (root_ / "asset" / "x.gltf").string();
    std::ofstream(path) << j.dump();
    return path;
  };
  GltfAsset a;
  ASSERT_TRUE(ReadGltf(write("sub/buf0.bin", false), &a, nullptr).ok());
  EXPECT_EQ(a.skinned_meshes.size(), original.skinned_meshes.size());
  Status s = ReadGltf(write("../outside/buf0.bin", false), &a, nullptr);
  ASSERT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("x.gltf: buffers[0].uri '../outside/buf0.bin' leaves the asset's folder"),
            std::string::npos)
      << s.message();
  EXPECT_TRUE(ReadGltf(write("../outside/buf0.bin", false), &a, nullptr, ExternalUris::kAllow).ok());
  s = ReadGltf(write("../outside/secret.bin", true), &a, nullptr);
  ASSERT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("images[0].uri '../outside/secret.bin' leaves the asset's folder"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace skinfit
