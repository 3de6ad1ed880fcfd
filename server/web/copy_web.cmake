# cmake -DSRC=server/web -DDST=BUILD/web -P copy_web.cmake
# The page's own files, and the files of three.js (from npm, pinned by
# package-lock.json) that the page imports: nothing of three is in the repo.
file(MAKE_DIRECTORY ${DST})
foreach(f index.html app.js viewer.js style.css)
  file(COPY_FILE ${SRC}/${f} ${DST}/${f} ONLY_IF_DIFFERENT)
endforeach()
set(three ${SRC}/node_modules/three)
set(three_files
  build/three.module.min.js
  build/three.core.min.js
  examples/jsm/loaders/GLTFLoader.js
  examples/jsm/loaders/DRACOLoader.js
  examples/jsm/utils/BufferGeometryUtils.js
  examples/jsm/controls/OrbitControls.js
  examples/jsm/libs/draco/gltf/draco_decoder.wasm
  examples/jsm/libs/draco/gltf/draco_wasm_wrapper.js
  LICENSE)
if(NOT EXISTS ${three}/package.json)
  message(WARNING "${three} is missing: run `npm ci` in ${SRC} (scripts/demo.sh and scripts/test.sh do); "
                  "the page will load without its viewer")
  return()
endif()
foreach(f ${three_files})
  get_filename_component(d ${DST}/lib/three/${f} DIRECTORY)
  file(MAKE_DIRECTORY ${d})
  file(COPY_FILE ${three}/${f} ${DST}/lib/three/${f} ONLY_IF_DIFFERENT)
endforeach()
