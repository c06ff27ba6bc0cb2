# tools: command-line tools that span the layers (they link the runtime and the client).
#   voxtrav_echo.cpp  voxtrav-echo: any of voxtrav's ROS 2 topics over DDS, summarised (input clouds
#                     through the runtime's decoder, risk maps through voxtrav::client)
if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-echo SOURCES voxtrav_echo.cpp LIBS voxtrav::runtime voxtrav::client
                                                          CLI11::CLI11)
endif()
