include(GoogleTest)
anamorph_test(core SOURCES core/test_camera.cpp model/test_splat_cloud.cpp model/test_demo_model.cpp DEPS anamorph::model)
anamorph_test(model_framing SOURCES model/test_framing.cpp DEPS anamorph::io anamorph::model)
# The model's own math: up axes and SH rotation (its vector kernels at every level).
anamorph_test(model SOURCES model/test_up_axis.cpp model/test_sh_rotation.cpp DEPS anamorph::model)
anamorph_test_simd_levels(model)
foreach(mod anim io rig field apply project render view cli studio)
  add_subdirectory(${mod})
endforeach()
add_subdirectory(install)
# The web export in headless Chromium (tests/web/test_export_web.mjs); exit 77 = skipped: Chromium cannot
# start or web/node_modules is absent (install-deps.sh runs `npm ci`).
if(TARGET anamorph)
  find_program(ANAMORPH_NODE node)
  if(ANAMORPH_NODE)
    add_test(NAME web_export COMMAND ${ANAMORPH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/test_export_web.mjs
             --anamorph $<TARGET_FILE:anamorph> --web ${PROJECT_SOURCE_DIR}/web --work ${CMAKE_CURRENT_BINARY_DIR}/web_export
             --data ${PROJECT_SOURCE_DIR}/../shared/data)
  else()
    add_test(NAME web_export COMMAND sh -c "echo 'web_export: SKIP: node is not installed (scripts/packages-test.txt: nodejs)'; test \"\${ANAMORPH_REQUIRE_ALL:-}\" = 1 && exit 1; exit 77")
  endif()
  set_tests_properties(web_export PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800)
  # A camera path in the page (export-web --path) against `anamorph shot` (tests/web/test_web_shot.mjs).
  if(ANAMORPH_NODE)
    add_test(NAME web_shot COMMAND ${ANAMORPH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/test_web_shot.mjs
             --anamorph $<TARGET_FILE:anamorph> --web ${PROJECT_SOURCE_DIR}/web --work ${CMAKE_CURRENT_BINARY_DIR}/web_shot)
    set_tests_properties(web_shot PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
    # A skinned character playing its clip in the page against `render -p --clip --time`
    # (tests/web/test_web_character.mjs).
    add_test(NAME web_character COMMAND ${ANAMORPH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/test_web_character.mjs
             --anamorph $<TARGET_FILE:anamorph> --web ${PROJECT_SOURCE_DIR}/web --work ${CMAKE_CURRENT_BINARY_DIR}/web_character)
    set_tests_properties(web_character PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
    # Turn layers in the page: its field values (WebGL2) against `bake`, its frames against `render -p`
    # (tests/web/test_web_turn.mjs).
    add_test(NAME web_turn COMMAND ${ANAMORPH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/test_web_turn.mjs
             --anamorph $<TARGET_FILE:anamorph> --web ${PROJECT_SOURCE_DIR}/web --work ${CMAKE_CURRENT_BINARY_DIR}/web_turn)
    set_tests_properties(web_turn PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
    # export-web --format sog: the SOG page against `render -p` and the default page (tests/web/test_web_sog.mjs).
    add_test(NAME web_sog COMMAND ${ANAMORPH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/test_web_sog.mjs
             --anamorph $<TARGET_FILE:anamorph> --web ${PROJECT_SOURCE_DIR}/web --work ${CMAKE_CURRENT_BINARY_DIR}/web_sog
             --data ${PROJECT_SOURCE_DIR}/../shared/data)
    set_tests_properties(web_sog PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3000)
  endif()
endif()
# The documents against the code (scripts/check-docs.py): links and anchors, repository paths and
# Type::member names in README.md and docs/*.md exist, and docs/cli.md (docs/studio.md) lists exactly
# the options of each command's --help.
if(TARGET anamorph)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_Interpreter_FOUND)
    set(_docs_check_args --anamorph $<TARGET_FILE:anamorph>)
    if(TARGET anamorph-studio)
      list(APPEND _docs_check_args --studio $<TARGET_FILE:anamorph-studio>)
    endif()
    add_test(NAME docs_check COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-docs.py
             --root ${PROJECT_SOURCE_DIR} ${_docs_check_args})
  else()
    add_test(NAME docs_check COMMAND sh -c "echo 'docs_check: SKIP: python3 is not installed'; test \"\${ANAMORPH_REQUIRE_ALL:-}\" = 1 && exit 1; exit 77")
  endif()
  set_tests_properties(docs_check PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
if(ANAMORPH_BUILD_PYTHON)
  add_subdirectory(python)
endif()
# The Blender add-on (blender/anamorph_blender) in headless Blender, rendering with Cycles on the CPU
# (tests/blender/test_addon.py). Exit 77 = skipped: no blender, no Python module, or Blender's Python
# cannot import it; with ANAMORPH_REQUIRE_ALL=1 each of these fails instead.
if(TARGET anamorph)
  find_program(ANAMORPH_BLENDER blender)
  if(ANAMORPH_BLENDER AND ANAMORPH_BUILD_PYTHON)
    add_test(NAME blender_addon
             COMMAND ${ANAMORPH_BLENDER} -b --factory-startup --python-exit-code 1
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon.py --
                     --cli $<TARGET_FILE:anamorph> --pythonpath ${PROJECT_BINARY_DIR}/python
                     --addon-dir ${PROJECT_SOURCE_DIR}/blender --work ${CMAKE_CURRENT_BINARY_DIR}/blender_addon)
  else()
    if(ANAMORPH_BLENDER)
      set(_anamorph_blender_why "the Python module is not built (-DANAMORPH_BUILD_PYTHON=OFF)")
    else()
      set(_anamorph_blender_why "blender is not installed (scripts/packages-test.txt: blender)")
    endif()
    add_test(NAME blender_addon
             COMMAND sh -c "if test \"\${ANAMORPH_REQUIRE_ALL:-}\" = 1; then echo 'blender_addon: FAIL: ${_anamorph_blender_why} (ANAMORPH_REQUIRE_ALL=1)'; exit 1; fi; echo 'blender_addon: SKIP: ${_anamorph_blender_why}'; exit 77")
  endif()
  set_tests_properties(blender_addon PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS blender)
endif()
