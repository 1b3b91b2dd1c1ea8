// Text the program writes is valid UTF-8 whatever it read: the escaping helpers, the
// JSON writer every module uses, and the CSV cell writer.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/utf8.hpp"

namespace aeroasis {
namespace {

TEST(Utf8, FindsTheFirstByteThatIsNotUtf8) {
  EXPECT_FALSE(FirstInvalidUtf8("plain ascii"));
  EXPECT_FALSE(FirstInvalidUtf8("Titan \xC3\xA9t\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x9B\xB8"));
  EXPECT_EQ(FirstInvalidUtf8("ab\xFF"
                             "cd"),
            2u);
  EXPECT_EQ(FirstInvalidUtf8("a\xC3"), 1u);             // cut short
  EXPECT_EQ(FirstInvalidUtf8("\xC0\xAF"), 0u);          // overlong '/'
  EXPECT_EQ(FirstInvalidUtf8("x\xED\xA0\x80"), 1u);     // a UTF-16 surrogate
  EXPECT_EQ(FirstInvalidUtf8("\xF4\x90\x80\x80"), 0u);  // above U+10FFFF
  EXPECT_EQ(FirstInvalidUtf8("\xE2\x82"
                             "A"),
            0u);  // bad continuation
}

TEST(Utf8, EscapesEachBadByteAndKeepsTheRest) {
  EXPECT_EQ(EscapeInvalidUtf8("ok \xC3\xA9"), "ok \xC3\xA9");
  EXPECT_EQ(EscapeInvalidUtf8("flight-\xFF\xFE/\xC3\xA9"), "flight-\\xFF\\xFE/\xC3\xA9");
  EXPECT_EQ(EscapeInvalidUtf8("\xE2\x82"), "\\xE2\\x82");
  EXPECT_FALSE(FirstInvalidUtf8(EscapeInvalidUtf8("\x80\xC0\xAF\xED\xA0\x80\xF5")));
}

TEST(JsonText, WritesNamesThatAreNotUtf8InsteadOfThrowing) {
  const nlohmann::json j = {
      {"flight", "out/\xFF-run"}, {"frames", {"a.jpg", "b\xFE.jpg"}}, {"key-\xFF", 3}};
  // What nlohmann::json does on its own: the abort.
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);
  const std::string text = JsonText(j, 2);
  EXPECT_FALSE(FirstInvalidUtf8(text));
  const nlohmann::json back = nlohmann::json::parse(text);
  EXPECT_EQ(back["flight"], "out/\\xFF-run");
  EXPECT_EQ(back["frames"][1], "b\\xFE.jpg");
  EXPECT_EQ(back["key-\\xFF"], 3);
}

TEST(JsonText, LeavesValidDocumentsAsDumpWritesThem) {
  const nlohmann::json j = {{"name", "caf\xC3\xA9"}, {"n", 1.5}, {"list", {1, 2}}};
  EXPECT_EQ(JsonText(j), j.dump());
  EXPECT_EQ(JsonText(j, 2), j.dump(2));
}

TEST(CsvCell, QuotesSeparatorsAndEscapesBadBytes) {
  EXPECT_EQ(CsvCell("IMG_1.jpg"), "IMG_1.jpg");
  EXPECT_EQ(CsvCell("a,b.jpg"), "\"a,b.jpg\"");
  EXPECT_EQ(CsvCell("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(CsvCell("x\xFF.jpg"), "x\\xFF.jpg");
  // What the project's own reader makes of a written cell.
  auto cells = SplitCsvLine(CsvCell("a,\"b\"") + "," + CsvCell("c"));
  ASSERT_TRUE(cells);
  ASSERT_EQ(cells->size(), 2u);
  EXPECT_EQ((*cells)[0], "a,\"b\"");
  EXPECT_EQ((*cells)[1], "c");
}

}  // namespace
}  // namespace aeroasis
