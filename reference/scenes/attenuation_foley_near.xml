<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'attenuation_foley_near': Foley's attenuation near its light, fatt = min(1/(c1 + c2·d + c3·d²), 1) (Foley eq. 16.8): a lamp on a wall, 0.6 above the floor; within d ≈ 1 of it c1 + c2·d + c3·d² is below 1 and the clamp holds fatt at 1, so the pool of light on the floor is no brighter than Ip·kd·(N·L) there and fades beyond. With shadows: the rays towards the lamp end at the wall it sits on, and stop ShadowEpsilon short of it (as Mitsuba's), so the wall does not shadow its own lamp. -->
    <integrator type="classic">
        <rgb name="Ia" value="1.0, 1.0, 1.0" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="0.7" y="2.0" z="3.0" />
        <vector name="fatt_light_0" x="0.2" y="0.3" z="0.5" />
        <boolean name="fatt_clamp_light_0" value="true" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="50.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.7, 2.0, 3.0" target="0.0, 0.3, -1.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="96" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_paper">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.1" />
        <float name="kd" value="0.8" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_wall">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.8" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="0.7, 0.75, 0.9" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="0.0" y="0.6" z="-1.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="3.0" y="3.0" z="3.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
            <translate x="0.0" y="0.0" z="2.0" />
        </transform>
        <ref id="mat_paper" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_1">
        <transform name="to_world">
            <scale x="3.0" y="1.5" z="1.0" />
            <translate x="0.0" y="1.5" z="-1.0" />
        </transform>
        <ref id="mat_wall" name="bsdf" />
    </shape>
</scene>
