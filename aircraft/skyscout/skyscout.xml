<?xml version="1.0"?>
<!--
  Hitec Skyscout class small UAV for skyscout (thesis: Lee 2015, section 4.1 and chapter 5).
  1.7 m span EPO pod-and-boom pusher, 1.23 kg (implied by the identified X_dt = 0.0080 m/s^2/gf),
  cruise 13 m/s at about 100 m.

  Frames: JSBSim structural frame (x aft, y right, z up) in metres. The CG and the aerodynamic
  reference point coincide, so every moment coefficient below is about the CG.

  Aerodynamic coefficients are run-time properties (skyscout/aero/*): sim/model_id/fit.py fits
  them to the identified linear model (aircraft/skyscout/identified.yaml) inside physical bounds
  (the table of bounds and sources is in sim/model_id/fit.py: CD0 0.03-0.05 by component build-up,
  Raymer, Aircraft Design 12.5, and Hoerner, Fluid-Dynamic Drag; Oswald e 0.7-0.9, Raymer eq.
  12.49; CL_alpha within 10 % of the Helmbold lifting-line slope 5.11/rad of this AR 9.63 wing,
  Anderson, Fundamentals of Aerodynamics 5.3) and to trim from 1.15 x the 1 g stall to 20 m/s with
  3 deg of elevator to spare and writes the fitted values back into this file
  between the FIT-BEGIN / FIT-END markers. Do not edit the values there by hand: run
  `python -m skyscout.sim.model_id.refit` (write mode).

  Sign conventions (stated once, here, and equal to gnc/state.py):
    fcs/aileron-pos-rad  > 0 rolls right   (Cl_da > 0)
    fcs/elevator-pos-rad > 0 trailing edge down, nose down (Cm_de < 0)
    fcs/rudder-pos-rad   > 0 trailing edge left, nose left (Cn_dr < 0)
  The thesis aileron has the opposite sign (L_da < 0): identified.yaml input_sign_to_project.
-->
<fdm_config name="skyscout" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author>skyscout project</author>
    <description>Hitec Skyscout class 1.7 m electric pusher, fitted to a flight-identified linear model</description>
    <version>1.0</version>
  </fileheader>

  <!--
    Geometry. Span 1.70 m is the thesis's (chapter 5). The wing area is not given: 0.30 m^2
    (mean chord 0.176 m, aspect ratio 9.6) sits between the EasyStar (S 0.212 m^2 at b 1.37 m)
    and the EPP-FPV (0.394 m^2 at 1.80 m) scaled to 1.7 m span; it gives a cruise CL of 0.39
    at 13 m/s, a typical small-UAV cruise lift coefficient. Tail: horizontal tail 0.055 m^2
    with arm 0.62 m (tail volume 0.64), vertical tail 0.030 m^2 (volume 0.036), boom class.
  -->
  <metrics>
    <wingarea unit="M2"> 0.300 </wingarea>
    <wingspan unit="M"> 1.700 </wingspan>
    <chord unit="M"> 0.1765 </chord>
    <htailarea unit="M2"> 0.055 </htailarea>
    <htailarm unit="M"> 0.620 </htailarm>
    <vtailarea unit="M2"> 0.030 </vtailarea>
    <vtailarm unit="M"> 0.620 </vtailarm>
    <location name="AERORP" unit="M">
      <x> 0.300 </x> <y> 0.0 </y> <z> 0.0 </z>
    </location>
    <location name="EYEPOINT" unit="M">
      <x> 0.10 </x> <y> 0.0 </y> <z> 0.02 </z>
    </location>
    <location name="VRP" unit="M">
      <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z>
    </location>
  </metrics>

  <!--
    Mass 1.23 kg (identified thrust derivative with throttle in gf). Inertias: the EasyStar's
    (0.91 kg, b 1.37 m: Ixx/Iyy/Izz 0.080/0.033/0.107 kg m^2) scaled by m b^2 gives Ixx 0.17;
    the fit moves them inside the bounds in sim/model_id/fit.py, which keep the triangle inequalities
    (Izz <= Ixx + Iyy etc.). ixz follows JSBSim's default convention (negated product of inertia).
  -->
  <mass_balance>
    <!-- FIT-BEGIN inertia -->
    <ixx unit="KG*M2"> 0.10351212 </ixx>
    <iyy unit="KG*M2"> 0.068505567 </iyy>
    <izz unit="KG*M2"> 0.14621503 </izz>
    <ixz unit="KG*M2"> -0.008 </ixz>
    <!-- FIT-END inertia -->
    <emptywt unit="KG"> 1.230 </emptywt>
    <location name="CG" unit="M">
      <x> 0.300 </x> <y> 0.0 </y> <z> 0.0 </z>
    </location>
  </mass_balance>

  <!--
    Ground contacts for a 1.2 kg airframe: nose, two wing tips, tail, all at CG height. The
    project's flights never land: a touch of the ground is a crash, and with the contacts at CG
    height the CG goes below the terrain as soon as they engage, so sim.plant.step_fault
    reports it within one step. The contacts only keep JSBSim finite after the impact.
    Stiffness 300 N/m (20.6 lbf/ft) keeps omega*dt ~ 0.15 at dt = 1/200 s (full-size stiffness
    explodes); damping near critical.
  -->
  <ground_reactions>
    <contact type="STRUCTURE" name="NOSE_SKID">
      <location unit="M"> <x> 0.05 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 20.6 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.8 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_TIP">
      <location unit="M"> <x> 0.30 </x> <y> -0.85 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 20.6 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.8 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_TIP">
      <location unit="M"> <x> 0.30 </x> <y> 0.85 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 20.6 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.8 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="TAIL">
      <location unit="M"> <x> 0.95 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 20.6 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.8 </damping_coeff>
    </contact>
  </ground_reactions>

  <!--
    Electric motor (Engines/skyscout_motor.xml, FGElectric, 104.6 W shaft power at full throttle)
    driving the APC 10x7E pusher propeller (Engines/apc_10x7e.xml, FGPropeller with the UIUC
    Propeller Data Site C_T(J), C_P(J) tables): 800 gf static thrust at full throttle at 100 m
    (identified.yaml throttle_gf_per_norm); the thrust falls with airspeed as the tables say
    (5.4 N at 13 m/s, 3.7 N at 20 m/s at full throttle). Pusher: the propeller sits behind the CG,
    thrust along the body x axis, the thrust line zT above the CG (fitted, sim/model_id/fit.py).
    The propeller's reaction torque (P / omega, ~0.05 N m at cruise) rolls the aircraft left: the
    trims hold it with a little right aileron.
  -->
  <propulsion>
    <engine file="skyscout_motor">
      <feed>0</feed>
      <thruster file="apc_10x7e">
        <location unit="M"> <x> 0.45 </x> <y> 0.0 </y> <z> 0.072798918 </z> </location>
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
      </thruster>
    </engine>
  </propulsion>

  <!--
    Flight control: normalised commands (plus the trim inputs FGTrim writes) -> surface
    deflections in radians, limited to +/-25 deg (0.4363 rad) and rate-limited to 10 rad/s
    (a hobby servo, 0.1 s per 60 deg). Positive norm = positive project sign (see top).
  -->
  <flight_control name="skyscout">
    <property value="0.4363">skyscout/fcs/max-deflection-rad</property>
    <channel name="Pitch">
      <summer name="fcs/pitch-trim-sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/elevator-demand-rad">
        <input>fcs/pitch-trim-sum</input>
        <gain>skyscout/fcs/max-deflection-rad</gain>
      </pure_gain>
      <actuator name="fcs/elevator-actuator">
        <input>fcs/elevator-demand-rad</input>
        <rate_limit>10.0</rate_limit>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output>fcs/elevator-pos-rad</output>
      </actuator>
    </channel>
    <channel name="Roll">
      <summer name="fcs/roll-trim-sum">
        <input>fcs/aileron-cmd-norm</input>
        <input>fcs/roll-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/aileron-demand-rad">
        <input>fcs/roll-trim-sum</input>
        <gain>skyscout/fcs/max-deflection-rad</gain>
      </pure_gain>
      <actuator name="fcs/aileron-actuator">
        <input>fcs/aileron-demand-rad</input>
        <rate_limit>10.0</rate_limit>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output>fcs/aileron-pos-rad</output>
      </actuator>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-trim-sum">
        <input>fcs/rudder-cmd-norm</input>
        <input>fcs/yaw-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <pure_gain name="fcs/rudder-demand-rad">
        <input>fcs/yaw-trim-sum</input>
        <gain>skyscout/fcs/max-deflection-rad</gain>
      </pure_gain>
      <actuator name="fcs/rudder-actuator">
        <input>fcs/rudder-demand-rad</input>
        <rate_limit>10.0</rate_limit>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output>fcs/rudder-pos-rad</output>
      </actuator>
    </channel>
  </flight_control>

  <!--
    Aerodynamics: stability-derivative model about the CG.
      CL = (1 - sigma) (CL0 + CLa alpha) + sigma 2 sign(alpha) sin^2(alpha) cos(alpha)
           + CLq q c/2V + CLde de
      sigma(alpha): smooth stall blend (stall at alpha_stall = 15 deg: attached CL ~1.43 there with
      the fitted CL0/CLa, a trimmed CLmax ~1.13 with the blend and the trim elevator's down-load:
      1 g stall 7.7 m/s at 1.23 kg; a sharp blend, so that the lift curve is linear to 13 deg) (Beard and McLain, Small Unmanned Aircraft, 2012,
      eq. 4.10) from the attached lift line to a flat plate, stall at +/- alpha_stall.
      CD = CD0 + K (CL0 + CLa alpha)^2 + CDbeta beta^2 (parabolic polar; its growth past the
      stall is close to the flat plate's 2 sin^2 alpha up to 30 deg)
      Cm = Cm0 + Cma alpha + Cmq q c/2V + Cmde de
      No alpha-dot terms: the identified model cannot separate them from the q terms (both
      enter its q-dot row), so CLq and Cmq carry the alpha-dot lag of the tail as well, and the
      model needs no previous-frame alpha-dot (which makes run_ic-based trim and finite
      differences exact).
      CY, Cl, Cn linear in beta, p b/2V, r b/2V, da, dr.
    Rates are skyscout/aero/[pqr]-rel-rad_sec: body rates relative to the air (see below). Deflections beyond the +/-25 deg limits cannot occur.
  -->
  <aerodynamics>
    <!-- FGTrim searches alpha here: past the stall the lift curve turns over and the bracket
         [-5, 20] deg has the same wdot sign at both ends at 10 m/s -->
    <alphalimits unit="DEG"> <min> -5.0 </min> <max> 14.0 </max> </alphalimits>
    <!-- FIT-BEGIN aero -->
    <property value="0.13011616">skyscout/aero/CL0</property>
    <property value="4.6126762">skyscout/aero/CLa</property>
    <property value="2">skyscout/aero/CLq</property>
    <property value="0.10000237">skyscout/aero/CLde</property>
    <property value="0.042197267">skyscout/aero/CD0</property>
    <property value="0.043267885">skyscout/aero/K</property>
    <property value="0.039024691">skyscout/aero/Cm0</property>
    <property value="-0.32365561">skyscout/aero/Cma</property>
    <property value="-5.3527793">skyscout/aero/Cmq</property>
    <property value="-0.2">skyscout/aero/Cmde</property>
    <property value="-0.41119666">skyscout/aero/CYb</property>
    <property value="0.2">skyscout/aero/CYp</property>
    <property value="8.6628525e-11">skyscout/aero/CYr</property>
    <property value="0.05">skyscout/aero/CYdr</property>
    <property value="-0.11102577">skyscout/aero/Clb</property>
    <property value="-0.3">skyscout/aero/Clp</property>
    <property value="0.15625981">skyscout/aero/Clr</property>
    <property value="0.099155292">skyscout/aero/Clda</property>
    <property value="0.023774638">skyscout/aero/Cldr</property>
    <property value="0.029455774">skyscout/aero/Cnb</property>
    <property value="-0.15">skyscout/aero/Cnp</property>
    <property value="-0.20202307">skyscout/aero/Cnr</property>
    <property value="0.017563787">skyscout/aero/Cnda</property>
    <property value="-0.039716541">skyscout/aero/Cndr</property>
    <!-- FIT-END aero -->
    <property value="0.2620">skyscout/aero/alpha_stall_rad</property>
    <property value="100.0">skyscout/aero/stall_blend_per_rad</property>
    <property value="0.1000">skyscout/aero/CDb</property>

    <!--
      Rotational turbulence. JSBSim's atmosphere/[pqr]-turb-rad_sec are read-only outputs of its
      own turbulence models, so a project wind model cannot inject air rotation there. The
      plant writes it into skyscout/air/[pqr]-rad_sec instead, and the rate-derivative terms
      see the body rates relative to the air: velocities/[pqr]-aero-rad_sec (which already
      removes JSBSim's own turbulence rates) minus these.
    -->
    <property value="0.0">skyscout/air/p-rad_sec</property>
    <property value="0.0">skyscout/air/q-rad_sec</property>
    <property value="0.0">skyscout/air/r-rad_sec</property>
    <function name="skyscout/aero/p-rel-rad_sec">
      <difference> <property>velocities/p-aero-rad_sec</property> <property>skyscout/air/p-rad_sec</property> </difference>
    </function>
    <function name="skyscout/aero/q-rel-rad_sec">
      <difference> <property>velocities/q-aero-rad_sec</property> <property>skyscout/air/q-rad_sec</property> </difference>
    </function>
    <function name="skyscout/aero/r-rel-rad_sec">
      <difference> <property>velocities/r-aero-rad_sec</property> <property>skyscout/air/r-rad_sec</property> </difference>
    </function>
    <function name="skyscout/aero/CL_attached">
      <sum>
        <property>skyscout/aero/CL0</property>
        <product> <property>skyscout/aero/CLa</property> <property>aero/alpha-rad</property> </product>
      </sum>
    </function>
    <function name="skyscout/aero/stall_sigma">
      <description>Beard and McLain eq. 4.10 blend: 0 attached, 1 stalled</description>
      <quotient>
        <sum>
          <value>1.0</value>
          <exp> <product> <value>-1.0</value> <property>skyscout/aero/stall_blend_per_rad</property>
            <difference> <property>aero/alpha-rad</property> <property>skyscout/aero/alpha_stall_rad</property> </difference>
          </product> </exp>
          <exp> <product> <property>skyscout/aero/stall_blend_per_rad</property>
            <sum> <property>aero/alpha-rad</property> <property>skyscout/aero/alpha_stall_rad</property> </sum>
          </product> </exp>
        </sum>
        <product>
          <sum> <value>1.0</value>
            <exp> <product> <value>-1.0</value> <property>skyscout/aero/stall_blend_per_rad</property>
              <difference> <property>aero/alpha-rad</property> <property>skyscout/aero/alpha_stall_rad</property> </difference>
            </product> </exp>
          </sum>
          <sum> <value>1.0</value>
            <exp> <product> <property>skyscout/aero/stall_blend_per_rad</property>
              <sum> <property>aero/alpha-rad</property> <property>skyscout/aero/alpha_stall_rad</property> </sum>
            </product> </exp>
          </sum>
        </product>
      </quotient>
    </function>
    <function name="skyscout/aero/CL_static">
      <sum>
        <product>
          <difference> <value>1.0</value> <property>skyscout/aero/stall_sigma</property> </difference>
          <property>skyscout/aero/CL_attached</property>
        </product>
        <product>
          <property>skyscout/aero/stall_sigma</property>
          <value>2.0</value>
          <sign> <property>aero/alpha-rad</property> </sign>
          <sin> <property>aero/alpha-rad</property> </sin>
          <sin> <property>aero/alpha-rad</property> </sin>
          <cos> <property>aero/alpha-rad</property> </cos>
        </product>
      </sum>
    </function>

    <axis name="LIFT">
      <function name="aero/force/lift">
        <description>Lift</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <property>skyscout/aero/CL_static</property>
            <product> <property>skyscout/aero/CLq</property> <property>aero/ci2vel</property> <property>skyscout/aero/q-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/CLde</property> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag">
        <description>Drag polar</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <property>skyscout/aero/CD0</property>
            <product> <property>skyscout/aero/K</property> <property>skyscout/aero/CL_attached</property> <property>skyscout/aero/CL_attached</property> </product>
            <product> <property>skyscout/aero/CDb</property> <property>aero/beta-rad</property> <property>aero/beta-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <description>Side force</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product> <property>skyscout/aero/CYb</property> <property>aero/beta-rad</property> </product>
            <product> <property>skyscout/aero/CYp</property> <property>aero/bi2vel</property> <property>skyscout/aero/p-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/CYr</property> <property>aero/bi2vel</property> <property>skyscout/aero/r-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/CYdr</property> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description>Rolling moment</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <property>skyscout/aero/Clb</property> <property>aero/beta-rad</property> </product>
            <product> <property>skyscout/aero/Clp</property> <property>aero/bi2vel</property> <property>skyscout/aero/p-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/Clr</property> <property>aero/bi2vel</property> <property>skyscout/aero/r-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/Clda</property> <property>fcs/aileron-pos-rad</property> </product>
            <product> <property>skyscout/aero/Cldr</property> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <description>Pitching moment</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <property>skyscout/aero/Cm0</property>
            <product> <property>skyscout/aero/Cma</property> <property>aero/alpha-rad</property> </product>
            <product> <property>skyscout/aero/Cmq</property> <property>aero/ci2vel</property> <property>skyscout/aero/q-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/Cmde</property> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description>Yawing moment</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <property>skyscout/aero/Cnb</property> <property>aero/beta-rad</property> </product>
            <product> <property>skyscout/aero/Cnp</property> <property>aero/bi2vel</property> <property>skyscout/aero/p-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/Cnr</property> <property>aero/bi2vel</property> <property>skyscout/aero/r-rel-rad_sec</property> </product>
            <product> <property>skyscout/aero/Cnda</property> <property>fcs/aileron-pos-rad</property> </product>
            <product> <property>skyscout/aero/Cndr</property> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
