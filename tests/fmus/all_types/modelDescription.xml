<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="all_types" instantiationToken="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="every FMI 3.0 value type, a structural parameter, a time event inside doStep (test FMU)"
  generationTool="hand-written for the hexapod tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="all_types" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true"
    canSerializeFMUState="true" hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Colour">
      <Item name="Red" value="1"/>
      <Item name="Green" value="2"/>
      <Item name="Blue" value="3"/>
    </EnumerationType>
    <EnumerationType name="Shade">
      <Item name="Light" value="1"/>
      <Item name="Dark" value="2"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="time" unit="s"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3" min="1" max="64" description="length of y_arr and of y_mat's rows"/>
    <Float32 name="p_f32" valueReference="10" causality="parameter" variability="fixed" start="1.5" description="the Float32 parameter"/>
    <Float64 name="p_f64" valueReference="11" causality="parameter" variability="fixed" start="2.5" description="the Float64 parameter"/>
    <Int8 name="p_i8" valueReference="12" causality="parameter" variability="fixed" start="-100" description="the Int8 parameter"/>
    <UInt8 name="p_u8" valueReference="13" causality="parameter" variability="fixed" start="200" description="the UInt8 parameter"/>
    <Int16 name="p_i16" valueReference="14" causality="parameter" variability="fixed" start="-30000" description="the Int16 parameter"/>
    <UInt16 name="p_u16" valueReference="15" causality="parameter" variability="fixed" start="60000" description="the UInt16 parameter"/>
    <Int32 name="p_i32" valueReference="16" causality="parameter" variability="fixed" start="-2000000000" description="the Int32 parameter"/>
    <UInt32 name="p_u32" valueReference="17" causality="parameter" variability="fixed" start="4000000000" description="the UInt32 parameter"/>
    <Int64 name="p_i64" valueReference="18" causality="parameter" variability="fixed" start="-9000000000000000000" description="the Int64 parameter"/>
    <UInt64 name="p_u64" valueReference="19" causality="parameter" variability="fixed" start="18000000000000000000" description="the UInt64 parameter"/>
    <Boolean name="p_bool" valueReference="20" causality="parameter" variability="fixed" start="false" description="the Boolean parameter"/>
    <String name="p_str" valueReference="21" causality="parameter" variability="fixed" description="the String parameter"><Start value="hello"/></String>
    <Binary name="p_bin" valueReference="22" causality="parameter" variability="fixed" description="the Binary parameter"><Start value="0badcafe"/></Binary>
    <Enumeration name="p_enum" valueReference="23" declaredType="Colour" causality="parameter" variability="fixed" start="2" description="the Enumeration parameter"/>
    <Float64 name="event_time" valueReference="24" causality="parameter" variability="fixed" start="0.1234" unit="s" description="y_event counts the crossing of this time, inside a step"/>
    <Float64 name="discard_after" valueReference="25" causality="parameter" variability="fixed" start="-1" unit="s" description="steps ending after this time (if >= 0) and longer than min_step are discarded"/>
    <Float64 name="min_step" valueReference="26" causality="parameter" variability="fixed" start="0.001" unit="s" description="steps up to this length are never discarded"/>
    <Float64 name="u_f64" valueReference="30" causality="input" variability="continuous" start="0" description="added to y_f64 and y_arr"/>
    <Int32 name="u_i32" valueReference="31" causality="input" variability="discrete" start="0" description="added to y_i32"/>
    <String name="u_str" valueReference="32" causality="input" variability="discrete" description="echoed by echo_str"><Start value="none"/></String>
    <Binary name="u_bin" valueReference="33" causality="input" variability="discrete" description="echoed by echo_bin"><Start value=""/></Binary>
    <UInt64 name="u_u64" valueReference="34" causality="input" variability="discrete" start="0" max="18446744073709551614" description="echoed by echo_u64 (max 2^64 - 2: a bound a float cannot hold)"/>
    <Enumeration name="u_enum" valueReference="35" declaredType="Colour" causality="input" variability="discrete" start="1" description="echoed by echo_enum"/>
    <Enumeration name="u_shade" valueReference="36" declaredType="Shade" causality="input" variability="discrete" start="1" description="echoed by echo_shade"/>
    <Float32 name="y_f32" valueReference="40" causality="output" variability="continuous" description="the Float32 output"/>
    <Float64 name="y_f64" valueReference="41" causality="output" variability="continuous" description="the Float64 output"/>
    <Int8 name="y_i8" valueReference="42" causality="output" variability="discrete" description="the Int8 output"/>
    <UInt8 name="y_u8" valueReference="43" causality="output" variability="discrete" description="the UInt8 output"/>
    <Int16 name="y_i16" valueReference="44" causality="output" variability="discrete" description="the Int16 output"/>
    <UInt16 name="y_u16" valueReference="45" causality="output" variability="discrete" description="the UInt16 output"/>
    <Int32 name="y_i32" valueReference="46" causality="output" variability="discrete" description="the Int32 output"/>
    <UInt32 name="y_u32" valueReference="47" causality="output" variability="discrete" description="the UInt32 output"/>
    <Int64 name="y_i64" valueReference="48" causality="output" variability="discrete" description="the Int64 output"/>
    <UInt64 name="y_u64" valueReference="49" causality="output" variability="discrete" description="the UInt64 output"/>
    <Boolean name="y_bool" valueReference="50" causality="output" variability="discrete" description="the Boolean output"/>
    <String name="y_str" valueReference="51" causality="output" variability="discrete" description="the String output"/>
    <Binary name="y_bin" valueReference="52" causality="output" variability="discrete" description="the Binary output"/>
    <Enumeration name="y_enum" valueReference="53" declaredType="Colour" causality="output" variability="discrete" description="the Enumeration output"/>
    <Float64 name="y_arr" valueReference="54" causality="output" variability="continuous" description="i t + u_f64, sized by n"><Dimension valueReference="1"/></Float64>
    <Int32 name="y_mat" valueReference="55" causality="output" variability="discrete" description="100 r + c + k, 2 x n"><Dimension start="2"/><Dimension valueReference="1"/></Int32>
    <Float64 name="y_event" valueReference="56" causality="output" variability="discrete" description="crossings of event_time so far"/>
    <UInt64 name="echo_u64" valueReference="57" causality="output" variability="discrete" description="u_u64"/>
    <Enumeration name="echo_enum" valueReference="58" declaredType="Colour" causality="output" variability="discrete" description="u_enum"/>
    <Enumeration name="echo_shade" valueReference="59" declaredType="Shade" causality="output" variability="discrete" description="u_shade"/>
    <Clock name="tick" valueReference="60" causality="output" variability="discrete" intervalVariability="triggered" description="a clock (event mode only)"/>
    <Float64 name="y_clocked" valueReference="61" causality="output" variability="discrete" clocks="60" description="k, clocked by tick"/>
    <String name="echo_str" valueReference="62" causality="output" variability="discrete" description="u_str"/>
    <Binary name="echo_bin" valueReference="63" causality="output" variability="discrete" description="u_bin"/>
    <Float64 name="y_stop" valueReference="64" causality="output" variability="discrete" unit="s" description="the stop time fmi3EnterInitializationMode was given, -1 if none; a step past it is an error"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="40"/>
    <Output valueReference="41"/>
    <Output valueReference="42"/>
    <Output valueReference="43"/>
    <Output valueReference="44"/>
    <Output valueReference="45"/>
    <Output valueReference="46"/>
    <Output valueReference="47"/>
    <Output valueReference="48"/>
    <Output valueReference="49"/>
    <Output valueReference="50"/>
    <Output valueReference="51"/>
    <Output valueReference="52"/>
    <Output valueReference="53"/>
    <Output valueReference="54"/>
    <Output valueReference="55"/>
    <Output valueReference="56"/>
    <Output valueReference="57"/>
    <Output valueReference="58"/>
    <Output valueReference="59"/>
    <Output valueReference="60"/>
    <Output valueReference="61"/>
    <Output valueReference="62"/>
    <Output valueReference="63"/>
    <Output valueReference="64"/>
  </ModelStructure>
</fmiModelDescription>
