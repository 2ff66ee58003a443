<mujoco model="kite">
  <compiler angle="radian"/>

  <option timestep="0.004" iterations="10">
    <flag contact="disable" autoreset="disable" island="disable"/>
  </option>

  <size nuserdata="3"/>

  <worldbody>
    <site name="anchor_front_left" size="0.05" pos="0 0.25 0" rgba="0.1 0.1 0.1 1"/>
    <site name="anchor_front_right" size="0.05" pos="0 -0.25 0" rgba="0.1 0.1 0.1 1"/>
    <site name="anchor_rear_left" size="0.05" pos="0 0.25 0" rgba="0.1 0.1 0.1 1"/>
    <site name="anchor_rear_right" size="0.05" pos="0 -0.25 0" rgba="0.1 0.1 0.1 1"/>
    <body name="particle_r0_c0" pos="-0.6 -2 24.9315">
      <joint name="particle_r0_c0_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r0_c0_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r0_c0_z" type="slide"/>
      <geom name="particle_r0_c0" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.24"/>
      <site name="particle_r0_c0" size="0.02"/>
    </body>
    <body name="particle_r0_c1" pos="-0.6 -1.41421 26.3457">
      <joint name="particle_r0_c1_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r0_c1_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r0_c1_z" type="slide"/>
      <geom name="particle_r0_c1" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.24"/>
      <site name="particle_r0_c1" size="0.02"/>
    </body>
    <body name="particle_r0_c2" pos="-0.6 0 26.9315">
      <joint name="particle_r0_c2_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r0_c2_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r0_c2_z" type="slide"/>
      <geom name="particle_r0_c2" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.24"/>
      <site name="particle_r0_c2" size="0.02"/>
    </body>
    <body name="particle_r0_c3" pos="-0.6 1.41421 26.3457">
      <joint name="particle_r0_c3_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r0_c3_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r0_c3_z" type="slide"/>
      <geom name="particle_r0_c3" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.24"/>
      <site name="particle_r0_c3" size="0.02"/>
    </body>
    <body name="particle_r0_c4" pos="-0.6 2 24.9315">
      <joint name="particle_r0_c4_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r0_c4_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r0_c4_z" type="slide"/>
      <geom name="particle_r0_c4" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.24"/>
      <site name="particle_r0_c4" size="0.02"/>
    </body>
    <body name="particle_r1_c0" pos="0.6 -2 24.9315">
      <joint name="particle_r1_c0_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r1_c0_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r1_c0_z" type="slide"/>
      <geom name="particle_r1_c0" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.16"/>
      <site name="particle_r1_c0" size="0.02"/>
    </body>
    <body name="particle_r1_c1" pos="0.6 -1.41421 26.3457">
      <joint name="particle_r1_c1_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r1_c1_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r1_c1_z" type="slide"/>
      <geom name="particle_r1_c1" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.16"/>
      <site name="particle_r1_c1" size="0.02"/>
    </body>
    <body name="particle_r1_c2" pos="0.6 0 26.9315">
      <joint name="particle_r1_c2_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r1_c2_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r1_c2_z" type="slide"/>
      <geom name="particle_r1_c2" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.16"/>
      <site name="particle_r1_c2" size="0.02"/>
    </body>
    <body name="particle_r1_c3" pos="0.6 1.41421 26.3457">
      <joint name="particle_r1_c3_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r1_c3_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r1_c3_z" type="slide"/>
      <geom name="particle_r1_c3" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.16"/>
      <site name="particle_r1_c3" size="0.02"/>
    </body>
    <body name="particle_r1_c4" pos="0.6 2 24.9315">
      <joint name="particle_r1_c4_x" type="slide" axis="1 0 0"/>
      <joint name="particle_r1_c4_y" type="slide" axis="0 1 0"/>
      <joint name="particle_r1_c4_z" type="slide"/>
      <geom name="particle_r1_c4" size="0.06" contype="0" conaffinity="0" rgba="0.9 0.3 0.1 1" mass="0.16"/>
      <site name="particle_r1_c4" size="0.02"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="link_r0_c0__r0_c1" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r0_c0"/>
      <site site="particle_r0_c1"/>
    </spatial>
    <spatial name="link_r0_c1__r0_c2" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r0_c1"/>
      <site site="particle_r0_c2"/>
    </spatial>
    <spatial name="link_r0_c2__r0_c3" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r0_c2"/>
      <site site="particle_r0_c3"/>
    </spatial>
    <spatial name="link_r0_c3__r0_c4" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r0_c3"/>
      <site site="particle_r0_c4"/>
    </spatial>
    <spatial name="link_r1_c0__r1_c1" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r1_c0"/>
      <site site="particle_r1_c1"/>
    </spatial>
    <spatial name="link_r1_c1__r1_c2" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r1_c1"/>
      <site site="particle_r1_c2"/>
    </spatial>
    <spatial name="link_r1_c2__r1_c3" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r1_c2"/>
      <site site="particle_r1_c3"/>
    </spatial>
    <spatial name="link_r1_c3__r1_c4" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.53073">
      <site site="particle_r1_c3"/>
      <site site="particle_r1_c4"/>
    </spatial>
    <spatial name="link_r0_c0__r1_c0" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.2">
      <site site="particle_r0_c0"/>
      <site site="particle_r1_c0"/>
    </spatial>
    <spatial name="link_r0_c1__r1_c1" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.2">
      <site site="particle_r0_c1"/>
      <site site="particle_r1_c1"/>
    </spatial>
    <spatial name="link_r0_c2__r1_c2" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.2">
      <site site="particle_r0_c2"/>
      <site site="particle_r1_c2"/>
    </spatial>
    <spatial name="link_r0_c3__r1_c3" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.2">
      <site site="particle_r0_c3"/>
      <site site="particle_r1_c3"/>
    </spatial>
    <spatial name="link_r0_c4__r1_c4" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.2">
      <site site="particle_r0_c4"/>
      <site site="particle_r1_c4"/>
    </spatial>
    <spatial name="link_r0_c0__r1_c1" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c0"/>
      <site site="particle_r1_c1"/>
    </spatial>
    <spatial name="link_r0_c1__r1_c0" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c1"/>
      <site site="particle_r1_c0"/>
    </spatial>
    <spatial name="link_r0_c1__r1_c2" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c1"/>
      <site site="particle_r1_c2"/>
    </spatial>
    <spatial name="link_r0_c2__r1_c1" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c2"/>
      <site site="particle_r1_c1"/>
    </spatial>
    <spatial name="link_r0_c2__r1_c3" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c2"/>
      <site site="particle_r1_c3"/>
    </spatial>
    <spatial name="link_r0_c3__r1_c2" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c3"/>
      <site site="particle_r1_c2"/>
    </spatial>
    <spatial name="link_r0_c3__r1_c4" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c3"/>
      <site site="particle_r1_c4"/>
    </spatial>
    <spatial name="link_r0_c4__r1_c3" width="0.01" rgba="0.2 0.4 0.9 1" springlength="1.94503">
      <site site="particle_r0_c4"/>
      <site site="particle_r1_c3"/>
    </spatial>
    <spatial name="link_r0_c0__r0_c2" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r0_c0"/>
      <site site="particle_r0_c2"/>
    </spatial>
    <spatial name="link_r0_c1__r0_c3" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r0_c1"/>
      <site site="particle_r0_c3"/>
    </spatial>
    <spatial name="link_r0_c2__r0_c4" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r0_c2"/>
      <site site="particle_r0_c4"/>
    </spatial>
    <spatial name="link_r1_c0__r1_c2" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r1_c0"/>
      <site site="particle_r1_c2"/>
    </spatial>
    <spatial name="link_r1_c1__r1_c3" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r1_c1"/>
      <site site="particle_r1_c3"/>
    </spatial>
    <spatial name="link_r1_c2__r1_c4" width="0.01" rgba="0.6 0.6 0.6 1" springlength="2.82843">
      <site site="particle_r1_c2"/>
      <site site="particle_r1_c4"/>
    </spatial>
    <spatial name="front_left" limited="true" range="0 25" solreflimit="0.008" solimplimit="0.99 0.999" width="0.008" rgba="0.9 0.9 0.9 1" springlength="25">
      <site site="anchor_front_left"/>
      <site site="particle_r0_c4"/>
    </spatial>
    <spatial name="front_right" limited="true" range="0 25" solreflimit="0.008" solimplimit="0.99 0.999" width="0.008" rgba="0.9 0.9 0.9 1" springlength="25">
      <site site="anchor_front_right"/>
      <site site="particle_r0_c0"/>
    </spatial>
    <spatial name="rear_left" limited="true" range="0 25" solreflimit="0.008" solimplimit="0.99 0.999" width="0.008" rgba="0.9 0.9 0.9 1" springlength="25">
      <site site="anchor_rear_left"/>
      <site site="particle_r1_c4"/>
    </spatial>
    <spatial name="rear_right" limited="true" range="0 25" solreflimit="0.008" solimplimit="0.99 0.999" width="0.008" rgba="0.9 0.9 0.9 1" springlength="25">
      <site site="anchor_rear_right"/>
      <site site="particle_r1_c0"/>
    </spatial>
  </tendon>

  <equality>

    <tendon name="link_r0_c0__r0_c1" tendon1="link_r0_c0__r0_c1" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c1__r0_c2" tendon1="link_r0_c1__r0_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c2__r0_c3" tendon1="link_r0_c2__r0_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c3__r0_c4" tendon1="link_r0_c3__r0_c4" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c0__r1_c1" tendon1="link_r1_c0__r1_c1" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c1__r1_c2" tendon1="link_r1_c1__r1_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c2__r1_c3" tendon1="link_r1_c2__r1_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c3__r1_c4" tendon1="link_r1_c3__r1_c4" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c0__r1_c0" tendon1="link_r0_c0__r1_c0" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c1__r1_c1" tendon1="link_r0_c1__r1_c1" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c2__r1_c2" tendon1="link_r0_c2__r1_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c3__r1_c3" tendon1="link_r0_c3__r1_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c4__r1_c4" tendon1="link_r0_c4__r1_c4" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c0__r1_c1" tendon1="link_r0_c0__r1_c1" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c1__r1_c0" tendon1="link_r0_c1__r1_c0" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c1__r1_c2" tendon1="link_r0_c1__r1_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c2__r1_c1" tendon1="link_r0_c2__r1_c1" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c2__r1_c3" tendon1="link_r0_c2__r1_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c3__r1_c2" tendon1="link_r0_c3__r1_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c3__r1_c4" tendon1="link_r0_c3__r1_c4" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c4__r1_c3" tendon1="link_r0_c4__r1_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c0__r0_c2" tendon1="link_r0_c0__r0_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c1__r0_c3" tendon1="link_r0_c1__r0_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r0_c2__r0_c4" tendon1="link_r0_c2__r0_c4" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c0__r1_c2" tendon1="link_r1_c0__r1_c2" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c1__r1_c3" tendon1="link_r1_c1__r1_c3" solref="0.008" solimp="0.99 0.999"/>

    <tendon name="link_r1_c2__r1_c4" tendon1="link_r1_c2__r1_c4" solref="0.008" solimp="0.99 0.999"/>
  </equality>

  <sensor>

    <tendonlimitfrc tendon="front_left" name="tension_front_left"/>

    <tendonlimitfrc tendon="front_right" name="tension_front_right"/>

    <tendonlimitfrc tendon="rear_left" name="tension_rear_left"/>

    <tendonlimitfrc tendon="rear_right" name="tension_rear_right"/>
  </sensor>
</mujoco>
