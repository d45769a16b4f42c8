<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="attitude">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="roll vs reference [rad]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/attitude/vector/x" color="#1f77b4"/>
       <curve name="/attitude_reference/vector/x" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="pitch vs reference [rad]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/attitude/vector/y" color="#1f77b4"/>
       <curve name="/attitude_reference/vector/y" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="yaw vs reference [rad]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/attitude/vector/z" color="#1f77b4"/>
       <curve name="/attitude_reference/vector/z" color="#d62728"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="control effort">
   <Container>
    <DockSplitter orientation="-" sizes="0.250000;0.250000;0.250000;0.250000" count="4">
     <DockArea name="body torques [N m]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/control_effort/wrench/torque/x" color="#1f77b4"/>
       <curve name="/control_effort/wrench/torque/y" color="#d62728"/>
       <curve name="/control_effort/wrench/torque/z" color="#1ac938"/>
      </plot>
     </DockArea>
     <DockArea name="thrust [N]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/control_effort/wrench/force/z" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="rotor speeds [rad/s]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/rotor_speeds/rotor_1/velocity" color="#1f77b4"/>
       <curve name="/rotor_speeds/rotor_2/velocity" color="#d62728"/>
       <curve name="/rotor_speeds/rotor_3/velocity" color="#1ac938"/>
       <curve name="/rotor_speeds/rotor_4/velocity" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="applied voltages [V]">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/rotor_speeds/rotor_1/effort" color="#1f77b4"/>
       <curve name="/rotor_speeds/rotor_2/effort" color="#d62728"/>
       <curve name="/rotor_speeds/rotor_3/effort" color="#1ac938"/>
       <curve name="/rotor_speeds/rotor_4/effort" color="#ff7f0e"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="lyapunov">
   <Container>
    <DockSplitter orientation="-" sizes="0.500000;0.500000" count="2">
     <DockArea name="V per axis">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/lyapunov/vector/x" color="#1f77b4"/>
       <curve name="/lyapunov/vector/y" color="#d62728"/>
       <curve name="/lyapunov/vector/z" color="#1ac938"/>
      </plot>
     </DockArea>
     <DockArea name="dV/dt per axis">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/lyapunov_rate/vector/x" color="#1f77b4"/>
       <curve name="/lyapunov_rate/vector/y" color="#d62728"/>
       <curve name="/lyapunov_rate/vector/z" color="#1ac938"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins/>
 <customMathEquations/>
 <snippets/>
</root>
