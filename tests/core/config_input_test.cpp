// Configuration and files from outside that yaml-cpp or the C++ library would take silently or
// abort on: each is an error naming the file and the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/read_file.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

std::string ParseError(const std::string& text) {
  auto doc = ConfigDocument::Parse(text, "test.yaml");
  if (!doc) return doc.error().message;
  const ConfigNode root = doc->Root();
  (void)root.Number("a", 0, 10, 0.0);
  (void)root.String("name", "");
  if (auto child = root.OptionalChild("wind")) (void)child->Number("speed", 0, 100, 0.0);
  auto s = doc->Finish();
  return s ? "" : s.error().message;
}

TEST(ConfigReader, RejectsARepeatedKeyNamingBothLines) {
  const std::string e = ParseError("a: 1\nname: x\na: 7\n");
  EXPECT_NE(e.find("test.yaml: line 3: a: repeated (first at line 1)"), std::string::npos) << e;
  const std::string nested = ParseError("wind:\n  speed: 1\n  speed: 2\n");
  EXPECT_NE(nested.find("line 3: wind.speed: repeated"), std::string::npos) << nested;
}

TEST(ConfigReader, RejectsAKeyThatIsAListOrAMapping) {
  std::string e = ParseError("[a, b]: 1\n");
  EXPECT_NE(e.find("test.yaml: line 1: top level: expected a field name as the key, got a list"),
            std::string::npos)
      << e;
  e = ParseError("wind:\n  {x: 1}: 2\n");
  EXPECT_NE(e.find("line 2: wind: expected a field name as the key, got a mapping"),
            std::string::npos)
      << e;
}

TEST(ConfigReader, SaysWhenNestingIsTooDeep) {
  const std::string deep = "a: " + std::string(600, '[') + std::string(600, ']') + "\n";
  const std::string e = ParseError(deep);
  EXPECT_NE(e.find("nested too deeply"), std::string::npos) << e;
  EXPECT_EQ(e.find("bad file"), std::string::npos) << e;
}

TEST(ConfigReader, AnAliasCycleOrAnAliasBombIsAnErrorNotACrash) {
  std::string e = ParseError("a: &x [1, *x]\n");
  EXPECT_NE(e.find("nested too deeply or too many values"), std::string::npos) << e;
  // Ten aliases of ten aliases, seven deep: ten million values once expanded.
  std::string bomb = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 7; ++i) {
    bomb += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) bomb += (k ? ", *l" : "*l") + std::to_string(i - 1);
    bomb += "]\n";
  }
  e = ParseError(bomb);
  EXPECT_NE(e.find("nested too deeply or too many values"), std::string::npos) << e;
}

TEST(ConfigReader, RejectsTextThatIsNotUtf8NamingTheField) {
  std::string e = ParseError("name: probe-\xFF\n");
  EXPECT_NE(e.find("test.yaml: line 1: name: expected UTF-8 text, got byte 0xFF at offset 6"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("'probe-\\xFF'"), std::string::npos) << e;
  e = ParseError(
      "wind:\n  sp\xC3"
      "eed: 1\n");
  EXPECT_NE(e.find("wind.sp\\xC3eed: expected UTF-8 text"), std::string::npos) << e;
}

TEST(ConfigReader, NamesAFolderGivenWhereAFileIsExpected) {
  const testing::UniqueTempDir tmp("config_folder_as_file");
  const fs::path& dir = tmp.path();
  auto doc = ConfigDocument::LoadFile(dir.string());
  ASSERT_FALSE(doc);
  EXPECT_NE(doc.error().message.find(dir.string() + ": is a folder, expected a file"),
            std::string::npos)
      << doc.error().message;
}

TEST(ReadWholeFile, SaysWhyAFileCannotBeOpened) {
  auto text = ReadWholeFile("/nonexistent/aeroasis/x.yaml");
  ASSERT_FALSE(text);
  EXPECT_NE(text.error().message.find("/nonexistent/aeroasis/x.yaml: cannot open: No such file"),
            std::string::npos)
      << text.error().message;
}

TEST(WriteFileAtomically, AFailedRenameGivesTheSystemsReasonNotSuccess) {
  const testing::UniqueTempDir tmp("atomic_rename_fails");
  const fs::path& dir = tmp.path();
  // The target is a folder that is not empty: the rename over it fails.
  fs::create_directories(dir / "target" / "inside");
  auto s = WriteFileAtomically((dir / "target").string(), "text");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("cannot rename"), std::string::npos) << s.error().message;
  EXPECT_EQ(s.error().message.find("Success"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("directory"), std::string::npos) << s.error().message;
  EXPECT_FALSE(fs::exists(dir / "target.tmp"));
}

TEST(SyncDirectory, SyncsAFolderAndNamesOneThatCannotBeOpened) {
  const testing::UniqueTempDir temp("sync_directory");
  const fs::path& dir = temp.path();
  EXPECT_TRUE(SyncDirectory(dir.string()));
  auto missing = SyncDirectory((dir / "missing").string());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find((dir / "missing").string()), std::string::npos)
      << missing.error().message;
  EXPECT_NE(missing.error().message.find("No such file"), std::string::npos)
      << missing.error().message;
  std::ofstream(dir / "file") << "x";
  EXPECT_FALSE(SyncDirectory((dir / "file").string())) << "a file is not a folder";
}

}  // namespace
}  // namespace aeroasis
