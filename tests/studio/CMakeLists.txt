anamorph_test(studio
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_document.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_session_files.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/test_file_browser.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_shot_edit.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/test_character_document.cpp
  DEPS anamorph::studio_doc anamorph::project anamorph::io)

# The app in a real window under Xvfb (skipped, return code 77, when xvfb-run is missing).
if(TARGET anamorph-studio)
  add_executable(studio_session_check ${CMAKE_CURRENT_SOURCE_DIR}/studio_session_check.cpp)
  target_link_libraries(studio_session_check PRIVATE anamorph::project anamorph::io anamorph::studio_doc)
  anamorph_warnings(studio_session_check)
  target_include_directories(studio_session_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)  # pick_scenes.h
  target_compile_definitions(studio_session_check PRIVATE ANAMORPH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  add_test(NAME studio_gui_session
           COMMAND studio_session_check $<TARGET_FILE:anamorph-studio> ${CMAKE_CURRENT_BINARY_DIR}/gui_session)
  set_tests_properties(studio_gui_session PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
  # The Timeline on the rigged demo bunny, checked against the CLI's `edit --clip --time --anchor` and
  # `render --clip --time`.
  if(TARGET anamorph)
    add_test(NAME studio_gui_character
             COMMAND studio_session_check $<TARGET_FILE:anamorph-studio> ${CMAKE_CURRENT_BINARY_DIR}/gui_character
                     --character $<TARGET_FILE:anamorph>)
    set_tests_properties(studio_gui_character PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
  endif()
endif()
