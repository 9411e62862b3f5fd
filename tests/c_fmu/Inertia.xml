<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by hand for tests/c_fmu/inertia.c. tests/c_fmu/build.py drops the interface not
     built and, for the variant without FMU state, sets canGetAndSetFMUstate="false". -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Inertia"
  guid="{3d709992-836b-4920-915d-e30fca0669a9}"
  description="Rotating inertia in the Modelica flange convention: J der(w) = tau + tau_load"
  author="frictioncosim"
  generationTool="frictioncosim tests/c_fmu (hand-written C)"
  variableNamingConvention="structured"
  numberOfEventIndicators="2">

  <ModelExchange modelIdentifier="Inertia" canGetAndSetFMUstate="true"
    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>

  <CoSimulation modelIdentifier="Inertia" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>

  <UnitDefinitions>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Modelica.Units.SI.Angle">
      <Real quantity="Angle" unit="rad" displayUnit="deg"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.AngularVelocity">
      <Real quantity="AngularVelocity" unit="rad/s" displayUnit="rpm"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.AngularAcceleration">
      <Real quantity="AngularAcceleration" unit="rad/s2"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Torque">
      <Real quantity="Torque" unit="N.m"/>
    </SimpleType>
    <SimpleType name="Modelica.Units.SI.Inertia">
      <Real quantity="MomentOfInertia" unit="kg.m2" min="0"/>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Events (Model Exchange)"/>
    <Category name="logStatusError" description="Refused calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="J" valueReference="0" causality="parameter"
      variability="fixed" description="Moment of inertia">
      <Real declaredType="Modelica.Units.SI.Inertia" start="1" min="1e-12" max="1e12"/>
    </ScalarVariable>
    <!-- 2 --><ScalarVariable name="phi_start" valueReference="1" causality="parameter"
      variability="fixed" description="Initial angle">
      <Real declaredType="Modelica.Units.SI.Angle" start="0"/>
    </ScalarVariable>
    <!-- 3 --><ScalarVariable name="w_start" valueReference="2" causality="parameter"
      variability="fixed" description="Initial angular velocity (0 if locked)">
      <Real declaredType="Modelica.Units.SI.AngularVelocity" start="0"/>
    </ScalarVariable>
    <!-- 4 --><ScalarVariable name="tau" valueReference="3" causality="input"
      description="Drive torque on the inertia (flange_a.tau)">
      <Real declaredType="Modelica.Units.SI.Torque" start="0"/>
    </ScalarVariable>
    <!-- 5 --><ScalarVariable name="tau_load" valueReference="4" causality="input"
      description="Load torque on the inertia (flange_b.tau), added to tau: a friction torque enters with the sign opposing the motion">
      <Real declaredType="Modelica.Units.SI.Torque" start="0"/>
    </ScalarVariable>
    <!-- 6 --><ScalarVariable name="phi" valueReference="5" causality="output"
      description="Absolute rotation angle">
      <Real declaredType="Modelica.Units.SI.Angle"/>
    </ScalarVariable>
    <!-- 7 --><ScalarVariable name="w" valueReference="6" causality="output"
      description="Angular velocity, der(phi)">
      <Real declaredType="Modelica.Units.SI.AngularVelocity" derivative="6"/>
    </ScalarVariable>
    <!-- 8 --><ScalarVariable name="a" valueReference="7" causality="output"
      description="Angular acceleration, der(w) = (tau + tau_load) / J (0 while locked)">
      <Real declaredType="Modelica.Units.SI.AngularAcceleration" derivative="7"/>
    </ScalarVariable>
    <!-- 9 --><ScalarVariable name="mode" valueReference="0" causality="parameter"
      variability="fixed" description="Co-Simulation integration: 0 exact for inputs held over the step (constant acceleration), 1 one explicit Euler step per communication step">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- 10 --><ScalarVariable name="revolutions" valueReference="1" causality="output"
      variability="discrete" description="Whole revolutions of the angle, floor(phi / (2 pi))">
      <Integer/>
    </ScalarVariable>
    <!-- 11 --><ScalarVariable name="locked" valueReference="0" causality="input"
      variability="discrete" description="Held at rest (w = 0, a = 0) while true">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 12 --><ScalarVariable name="held" valueReference="1" causality="output"
      variability="discrete" description="The lock is in effect: from the next communication step (CS), from the event (ME)">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies="6"/>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="4 5 11"/>
      <Unknown index="10" dependencies="6"/>
      <Unknown index="12" dependencies="11"/>
    </Outputs>
    <Derivatives>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="4 5 11"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="6" dependencies="2"/>
      <Unknown index="7" dependencies="3 11"/>
      <Unknown index="8" dependencies="1 4 5 11"/>
      <Unknown index="10" dependencies="2"/>
      <Unknown index="12" dependencies="11"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
