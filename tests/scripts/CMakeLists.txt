# Tests of the Python scripts in scripts/: render-risk-map renders a synthetic risk map CSV to a
# PNG of the expected size and refuses malformed files with a message (pytest on /usr/bin/python3).
add_test(NAME scripts_render_risk_map
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/test_render_risk_map.py)
set_tests_properties(scripts_render_risk_map PROPERTIES
  ENVIRONMENT "VOXTRAV_RENDER_RISK_MAP=${PROJECT_SOURCE_DIR}/scripts/render-risk-map"
  TIMEOUT 120 LABELS python)
