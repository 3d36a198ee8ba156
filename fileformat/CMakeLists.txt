# usd-artbody's USD file format plugin (a thin SdfFileFormat shim; the readers are Python).
#
# Two ways to build it:
#  * against the pip usd-core wheel (default): the wheel's monolithic libusd_ms-<hash>.so beside
#    the installed pxr, headers from PyPI's pxr-*-dev packages (cmake/usd_core_info.py);
#  * against a studio's own USD: -DARTBODY_USE_PXR_CONFIG=ON -Dpxr_DIR=<USD>/  (pxrConfig.cmake).
cmake_minimum_required(VERSION 3.20)
project(usd_artbody_fileformat LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
add_compile_options(-Wno-deprecated)

# The extensions served, one SdfFileFormat class each (formats.inc, plugInfo.json).
set(ARTBODY_EXTENSIONS iv wrl vrml obj stl ply off gltf glb bvh CACHE STRING "extensions to register")
option(ARTBODY_USE_PXR_CONFIG "build against a USD found by find_package(pxr)" OFF)
set(ARTBODY_PLUGIN_NAME artbodyFileFormat)

find_package(Python COMPONENTS Interpreter REQUIRED)

add_library(artbody_fileformat MODULE src/artbody_file_format.cpp)
set_target_properties(artbody_fileformat PROPERTIES PREFIX "lib" OUTPUT_NAME artbodyFileFormat)
target_include_directories(artbody_fileformat PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_compile_definitions(artbody_fileformat PRIVATE
  MFB_PACKAGE_NAME=${ARTBODY_PLUGIN_NAME} MFB_ALT_PACKAGE_NAME=${ARTBODY_PLUGIN_NAME})
target_link_libraries(artbody_fileformat PRIVATE ${CMAKE_DL_LIBS})

if(ARTBODY_USE_PXR_CONFIG)
  find_package(pxr CONFIG REQUIRED)
  target_include_directories(artbody_fileformat PRIVATE ${PXR_INCLUDE_DIRS})
  target_link_libraries(artbody_fileformat PRIVATE sdf tf)
  set(ARTBODY_BUILD_KIND "pxrConfig")
  set(ARTBODY_USD_VERSION "${PXR_VERSION}")
  set(ARTBODY_USD_LIB "")
  set(ARTBODY_PYTHON_VERSION "")
else()
  execute_process(
    COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/usd_core_info.py
            ${CMAKE_CURRENT_BINARY_DIR}/usd_core.cmake
    RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "cannot find usd-core or its headers (see the line above)")
  endif()
  include(${CMAKE_CURRENT_BINARY_DIR}/usd_core.cmake)
  set(ARTBODY_BUILD_KIND "usd-core")
  target_include_directories(artbody_fileformat SYSTEM PRIVATE ${ARTBODY_PXR_INCLUDE})
  # The wheel's library was built with the new C++11 ABI and without TBB/Python in our headers.
  target_compile_definitions(artbody_fileformat PRIVATE _GLIBCXX_USE_CXX11_ABI=1)
  target_link_libraries(artbody_fileformat PRIVATE ${ARTBODY_USD_LIB})
  get_filename_component(_usd_libs_dir ${ARTBODY_USD_LIB} DIRECTORY)
  # Installed: site-packages/usd_artbody_fileformat/ -> site-packages/usd_core.libs/;
  # built in place: the absolute folder.
  set_target_properties(artbody_fileformat PROPERTIES
    BUILD_RPATH "${_usd_libs_dir}"
    INSTALL_RPATH "$ORIGIN/../usd_core.libs")
  target_link_options(artbody_fileformat PRIVATE -Wl,--no-undefined)
  get_filename_component(ARTBODY_USD_LIB ${ARTBODY_USD_LIB} NAME)
endif()

# formats.inc and plugInfo.json from the one extension list.
set(_inc "")
set(_types "")
foreach(ext IN LISTS ARTBODY_EXTENSIONS)
  string(APPEND _inc "ARTBODY_FORMAT(${ext})\n")
  if(_types)
    string(APPEND _types ",\n")
  endif()
  string(APPEND _types "                \"ArtbodyFileFormat_${ext}\": {\n"
    "                    \"bases\": [\"SdfFileFormat\"],\n"
    "                    \"displayName\": \"usd-artbody .${ext} reader\",\n"
    "                    \"extensions\": [\"${ext}\"],\n"
    "                    \"formatId\": \"artbody_${ext}\",\n"
    "                    \"primary\": true,\n"
    "                    \"supportsEditing\": false,\n"
    "                    \"supportsWriting\": false,\n"
    "                    \"target\": \"usd\"\n"
    "                }")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/formats.inc "${_inc}")
set(ARTBODY_PLUGIN_TYPES "${_types}")
string(REPLACE ";" "\", \"" ARTBODY_EXTENSIONS_JSON "${ARTBODY_EXTENSIONS}")
configure_file(src/plugInfo.json.in ${CMAKE_CURRENT_BINARY_DIR}/plugInfo.json @ONLY)
configure_file(src/build_info.json.in ${CMAKE_CURRENT_BINARY_DIR}/build_info.json @ONLY)

# The Python package (scikit-build-core puts it in the wheel; its .pth registers the plugin).
if(DEFINED SKBUILD_PLATLIB_DIR)
  install(TARGETS artbody_fileformat LIBRARY DESTINATION usd_artbody_fileformat)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/plugInfo.json
                ${CMAKE_CURRENT_BINARY_DIR}/build_info.json
          DESTINATION usd_artbody_fileformat)
  install(FILES usd_artbody_fileformat.pth DESTINATION ${SKBUILD_PLATLIB_DIR})
endif()
