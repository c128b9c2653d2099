#pragma once
// Small GDAL helpers for tests: write a raster, read one back.

#include <cpl_conv.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace parterra::test {

struct Raster {
  int width = 0;
  int height = 0;
  std::vector<double> values; // row-major
  std::array<double, 6> geoTransform{};
  bool hasNodata = false;
  double nodata = 0;
  double at(int x, int y) const { return values[std::size_t(y) * width + x]; }
};

inline Raster readRaster(const std::string& path) {
  GDALAllRegister();
  Raster r;
  std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) {
    return r;
  }
  r.width = ds->GetRasterXSize();
  r.height = ds->GetRasterYSize();
  ds->GetGeoTransform(r.geoTransform.data());
  GDALRasterBand* band = ds->GetRasterBand(1);
  int has = 0;
  r.nodata = band->GetNoDataValue(&has);
  r.hasNodata = has != 0;
  r.values.resize(std::size_t(r.width) * r.height);
  if (band->RasterIO(GF_Read, 0, 0, r.width, r.height, r.values.data(), r.width, r.height, GDT_Float64, 0, 0,
                     nullptr) != CE_None) {
    r.values.clear();
  }
  return r;
}

// Writes a one-band GeoTIFF; epsg 0 leaves it unreferenced.
inline bool writeRaster(const std::string& path, const Raster& r, GDALDataType type, int epsg, bool setNodata = false) {
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  std::unique_ptr<GDALDataset> ds(driver->Create(path.c_str(), r.width, r.height, 1, type, nullptr));
  if (!ds) {
    return false;
  }
  if (epsg != 0) {
    auto gt = r.geoTransform;
    ds->SetGeoTransform(gt.data());
    OGRSpatialReference srs;
    srs.importFromEPSG(epsg);
    ds->SetSpatialRef(&srs);
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (setNodata) {
    band->SetNoDataValue(r.nodata);
  }
  auto values = r.values;
  return band->RasterIO(GF_Write, 0, 0, r.width, r.height, values.data(), r.width, r.height, GDT_Float64, 0, 0,
                        nullptr) == CE_None;
}

} // namespace parterra::test
