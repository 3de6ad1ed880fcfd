add_library(pare_io STATIC
  src/atomic_file.cpp
  src/draco_codec.cpp
  src/draco_header.cpp
  src/draco_stream_format.cpp
  src/draco_stream_reader.cpp
  src/draco_stream_writer.cpp
  src/glb.cpp
  src/mesh_io.cpp
  src/mesh_stream.cpp
  src/sniff.cpp
  src/obj.cpp
  src/ply.cpp
  src/ply_reader.cpp
  src/ply_writer.cpp
  src/stl.cpp)
target_include_directories(pare_io PUBLIC include PRIVATE src)
target_link_libraries(pare_io PUBLIC pare_core)
# Volumes (NIfTI-1, NRRD) for isosurface extraction; zlib inflates .nii.gz and gzip NRRD.
target_sources(pare_io PRIVATE src/volume_io.cpp src/nifti.cpp src/nrrd.cpp)
target_link_libraries(pare_io PRIVATE ZLIB::ZLIB)
# Draco (Debian libdraco-dev) and oneTBB (parallel chunk encoding) stay private:
# no Draco or TBB type appears in a public io header.
find_package(draco CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
target_link_libraries(pare_io PRIVATE draco::draco TBB::tbb nlohmann_json::nlohmann_json)
# DICOM series (Debian libgdcm-dev): GDCM parses and decodes, private to io.
find_package(GDCM CONFIG REQUIRED)
target_sources(pare_io PRIVATE src/dicom.cpp src/isolated.cpp)
target_link_libraries(pare_io PRIVATE gdcmMSFF)
