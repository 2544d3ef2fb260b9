#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tbt/dds/participant.hpp"

namespace {

TEST(Profiles, ShippedFileDefinesEveryProfileTheTopicsUse) {
  auto r = tbt::dds::load_profiles(TBT_DEFAULT_DDS_PROFILES);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->size(), std::size(tbt::topics::kProfileNames));
}

TEST(Profiles, MissingFileIsRefusedByName) {
  auto r = tbt::dds::load_profiles("/nonexistent/tbt-profiles.xml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent/tbt-profiles.xml"), std::string::npos);
}

TEST(Profiles, FileLackingAProfileIsRefusedWithItsName) {
  // A file with a reader "sensor" only: every writer profile is missing, "sensor" first.
  auto path = std::filesystem::temp_directory_path() / "tbt_profiles_incomplete.xml";
  std::ofstream(path) << R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
<data_reader profile_name="tbt_test_only_reader"><qos><reliability><kind>BEST_EFFORT</kind></reliability></qos></data_reader>
</profiles></dds>)";
  // The shipped file is not loaded in this process yet: the check must fail on this file alone.
  auto r = tbt::dds::load_profiles(path.string());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("data_writer profile_name=\"sensor\""), std::string::npos)
      << r.error().message;
}

TEST(Profiles, DomainIdFromEnvironmentIsValidated) {
  ::setenv("TBT_DOMAIN_ID", "999", 1);
  auto r = tbt::dds::default_domain_id();
  EXPECT_FALSE(r);
  ::setenv("TBT_DOMAIN_ID", "7", 1);
  auto ok = tbt::dds::default_domain_id();
  ASSERT_TRUE(ok);
  EXPECT_EQ(*ok, 7);
}

}  // namespace
